"""Where the robot is on the map: the localizer protocol, dead reckoning and sonar Monte Carlo
localization."""
