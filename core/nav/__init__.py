"""The navigator's parts: settings and value types, planning, recovery and guards."""
