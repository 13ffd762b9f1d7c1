"""Kinematic calibration of the SST: error model, identification, pose selection (see docs/calibration.md)."""
