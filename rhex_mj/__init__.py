"""rhex-mj: a MuJoCo simulator and design-study toolkit for a hybrid RHex hexapod."""

__version__ = "0.1.0"
