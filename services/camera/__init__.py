"""The head camera service: renders the RGB-D head camera from the simulator's state, off the physics loop."""
