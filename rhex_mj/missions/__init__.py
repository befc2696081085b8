"""The missions layer: a mission file parsed once (``spec``), built into a simulation and run
(``ground``; ``hybrid`` for the pond and the wall, whose obstacles are ``obstacles`` and whose
verdict is ``judge``), all reached through ``registry.run_mission``. An obstacle kind is one
class in ``obstacles``; a mission file's key is one field in ``spec``."""
