"""The project's QoS profiles, defined once (Nav2 style: chosen per topic)."""

from __future__ import annotations

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

# Maps and latched state: a late subscriber still gets the last map.
MAP_QOS = QoSProfile(
    depth=1,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

# High-rate sensor streams that may drop in free-running mode.
SCAN_QOS = qos_profile_sensor_data

# Lockstep traffic (scans, odometry, commands, acks): nothing may be lost or the simulator waits.
RELIABLE_QOS = QoSProfile(
    depth=10,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

# Lockstep acknowledgements (/sim/step_ack): one per consumer and step, none may be lost.
ACK_QOS = QoSProfile(
    depth=100,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

# /clock as rclpy's time source subscribes to it.
CLOCK_QOS = QoSProfile(
    depth=1,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)


def sensor_qos(lockstep: bool) -> QoSProfile:
    """Scan/odometry QoS: reliable in lockstep (every step must arrive), sensor-data otherwise."""
    return RELIABLE_QOS if lockstep else SCAN_QOS
