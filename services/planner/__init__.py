"""The planner: pure control laws and the task state machine of seed 001 (sections II, IV, V),
and the thin service that wires them to the bus."""
