"""The REST and WebSocket API under ``/api/v1``."""
