"""RGB-D SLAM for the head camera: visual odometry against keyframes (Open3D), fused with the
base odometry and the joint encoders in a small error-state filter (docs/vision.md, "SLAM")."""
