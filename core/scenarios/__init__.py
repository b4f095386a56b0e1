"""Offline runners on one episode loop, every result judged on the simulator's true pose.

A mission (:mod:`.mission`), the thesis' tracking tests (:mod:`.thesis`, :mod:`.tracking`,
:mod:`.metrics`), the courtyard (:mod:`.courtyard`), randomized missions (:mod:`.missions`),
BARN (:mod:`.barn`) and a shift of consecutive transport legs (:mod:`.shift`); the mission,
courtyard, BARN and shift runners drive through :func:`.episode.run_episode`.
"""
