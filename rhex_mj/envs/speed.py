"""placeholder"""
def env_steps_per_second(*a, **k):
    raise NotImplementedError
