"""The operator console: the viser scene and the dashboard page (imports ``core`` only)."""
