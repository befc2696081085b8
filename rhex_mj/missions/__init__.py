"""The missions layer: mission specs, worlds and their judges, and the registry that runs them."""
