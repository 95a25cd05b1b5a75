"""Human-like motion (seed 000): demonstrations, GMM/GMR and gaze models, per-limb controllers, the minimum-jerk baseline."""
