"""The physics layer: the model, the forces MuJoCo does not make, the step loop."""
