"""The textured can without a marker (seed 001, section III, what BLORT does): features learned
offline from rendered views of the can's model, matched at run time, RANSAC-PnP, a cylinder of the
can's known radius fitted to the depth, verification against the known label, and a tracker."""
