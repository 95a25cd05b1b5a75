"""Human demonstrations of the six actions: one :class:`Demonstration` type, two sources (a seeded
generator grounded in human motor control, and an importer of OptiTrack Motive CSV exports with
gaze fixations), stored as MCAP in the project's schemas."""
