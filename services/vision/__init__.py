"""Vision (seed 001, section III): markers, textured objects, body parts, RGB-D SLAM."""
