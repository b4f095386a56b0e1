"""carga as a VDA 5050 2.1 vehicle over MQTT: orders and instant actions in; state,
visualization, connection and factsheet out. ``Vda5050Bridge`` wires it to the runtime."""

from server.vda5050.bridge import Vda5050Bridge
from server.vda5050.settings import Vda5050Settings

__all__ = ["Vda5050Bridge", "Vda5050Settings"]
