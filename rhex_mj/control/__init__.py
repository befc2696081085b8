"""The control layer: the gait and the flight pilot (controllers that return commands)."""
