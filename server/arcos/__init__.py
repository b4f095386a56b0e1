"""The ARCOS client-server protocol of Pioneer robots (see ``docs/arcos-protocol.md``).

``framing``/``commands``/``sip``/``config``/``packets`` are the pure codec (protocol units);
``params`` is the one place those units become SI; ``client.ArcosClient`` drives a robot over
TCP or serial; ``sim_server.SimServer`` serves a simulated one the way MobileSim does.
"""
