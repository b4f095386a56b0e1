"""The navigator and its parts: the navigator (``navigator.py``) composed of an avoidance
strategy, a path follower with its governed clock, goal and progress checkers, a replanning
policy and the localizer; settings and value types, planning, recovery and guards."""
