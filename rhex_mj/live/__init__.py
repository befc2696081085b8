"""The live layer: the viewer and its hot reload."""
