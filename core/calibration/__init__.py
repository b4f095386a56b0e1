"""Odometry calibration: the UMBmark bidirectional square test and the ARIA corrections."""
