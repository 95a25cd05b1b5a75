"""Per-limb 200 Hz controllers (eyes, head, torso, right arm) that execute seed 000's motion goals."""
