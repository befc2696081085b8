"""The course missions (issue 12): a seeded obstacle course (``terrain``), the walkable limits
measured on it (``walkability``), what the robot's rangefinders tell it about the course ahead
(``sensing``), the planners that decide from them (``planner``), and the mission that walks and
flies it (``mission``). The generator's obstacle records are for the oracle planner and the
judge only; a sensing planner gets ``sensing.SensorView``s and nothing else."""
