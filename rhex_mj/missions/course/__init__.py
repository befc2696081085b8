"""The course missions (issue 12): a seeded obstacle course (``terrain``), what the robot's
rangefinders tell it about the course ahead (``sensing``), and the mission that walks and flies
it (``mission``). The generator's obstacle records are for the oracle planner and the judge
only; a planner that senses gets ``sensing.SensorView`` and nothing else."""
