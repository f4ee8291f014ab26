"""MAVLink: the deployed agents on a real autopilot (PX4, ArduPilot) and a simulated one.

``frames`` converts between the project's ENU frame and MAVLink's local NED frame,
``setpoints`` turns agent commands into SET_POSITION_TARGET_LOCAL_NED and back, ``link``
holds the connection (heartbeats, message intervals, modes), ``vehicle`` is the agents'
:class:`~dmpc_codegen.plants.Vehicle` on an autopilot, and ``autopilot_sim`` is a
MAVLink-speaking simulated autopilot around the project's plant (not PX4: its offboard subset).
"""
