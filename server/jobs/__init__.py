"""Transport jobs for a factory MES: the job state machine (``models``), a persistent store
(``store``: SQLite by default, PostgreSQL for a fleet sharing one queue, opened from a URL by
``factory``, schema ``migrations`` in code), the ``dispatcher`` that runs jobs on this
console's robot, job ``events`` (telemetry and webhooks) and the ``service`` the API calls."""
