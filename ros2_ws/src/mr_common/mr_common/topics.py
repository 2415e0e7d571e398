# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The topic contract of the mrsus graph: names, types, roles, field meaning, QoS, limits.

This is the one module that says what travels between the nodes
(``docs/architecture.md``, section 2). The plant, inverse, controller and
recorder nodes, the graph runner, the recording reader and a hardware bridge
all take names, types, field mapping, roles and QoS from here; the rest of
``mr_common`` is the plumbing that carries them (:mod:`.wire` for the bytes,
:mod:`.diagnostics` for the reports, :mod:`.answering` and :mod:`.runner`
for the nodes).

Topics (relative names, so one namespace per wheel corner works)
-----------------------------------------------------------------

Each entry: topic, type, from -> to, then its fields (SI units).

``body/velocity``: geometry_msgs/TwistStamped, plant -> controller
    ``twist.linear.z`` sprung-mass velocity, m/s, up +
``damper/state``: geometry_msgs/Vector3Stamped, plant -> controller, inverse
    ``x`` stroke x_b - x_w (m, times the installation ratio), ``y`` stroke rate (m/s),
    ``z`` damper force (N)
``damper/force_request``: geometry_msgs/WrenchStamped, controller -> inv.
    ``wrench.force.z`` desired damper force (N)
``damper/current_command``: geometry_msgs/Vector3Stamped, inverse or controller -> plant
    ``x`` coil current (A) in [0, I_max]; ``y`` the force it answers (N), NaN for a
    current law
``body/acceleration``: geometry_msgs/AccelStamped, plant -> recorder
    ``accel.linear.z`` sprung-mass acceleration, m/s^2
``wheel/dynamic_load``: geometry_msgs/WrenchStamped, plant -> recorder
    ``wrench.force.z`` k_t (x_w - x_r), N
``/clock``: rosgraph_msgs/Clock, plant (lockstep)
    simulated time, after every step
``diagnostics``: diagnostic_msgs/DiagnosticArray, every node
    loop statistics and drop counters (below)

Full vehicle (four corners): every topic above but ``/clock`` once per corner under
``<corner>/`` (:data:`CORNER_TOPICS`; ``front_left/body/velocity`` is the sprung-mass
velocity at that corner), plus ``body/modal_velocity`` (TwistStamped) and
``body/modal_acceleration`` (AccelStamped): ``linear.z`` heave, ``angular.y`` pitch,
``angular.x`` roll (:data:`MODAL_TOPICS`), and one ``/clock``; :func:`full_vehicle_topics`
lists them all.

Rules
-----
* **Stamps.** The plant stamps the four state topics of sample k alike
  (lockstep: simulated time k dt; realtime: the ROS clock when sample k was
  taken). Every answer (force request, current command) carries in
  ``header.stamp`` the stamp of the state sample it answers, so the plant
  measures the round trip and counts stale commands, and a hardware bridge
  can do the same.
* **Current laws skip the inverse.** Passive and skyhook compute a current:
  the controller publishes it directly on ``damper/current_command`` (``x``
  the current, ``y`` NaN) and the inverse node stays idle. Force laws (fuzzy,
  ours) publish ``damper/force_request``; the inverse answers on
  ``damper/current_command`` with ``y`` = the request.
* **Bad inputs are dropped, counted, never passed on.** A message with a NaN
  or inf in any of its contract fields, or a value outside :data:`LIMITS`
  (for a current command: ``x`` outside [0, I_max]), is dropped; the
  receiver counts it in its diagnostics (``dropped``) and keeps looping.
  ``y`` of a current command is informational and may be NaN; the plant
  checks ``x`` only. Each refusal is also logged, at most once a second per
  topic and reason, with the count so far (:class:`Refusals`).
* **Stamps from the past or the future.** A current command that answers no
  awaited sample is ignored and counted (``late``). A state or request whose
  stamp pairs with nothing (from the past, or more than ``reset_gap_s``
  ahead) is dropped when the next sample completes and counted
  (``unmatched``); it never resets the node.
* **A plant restart** shows as a whole sample (every input topic) whose stamp
  goes backwards, or (realtime) a gap of more than the receiver's
  ``reset_gap_s``; controller and inverse then reset their state (Elman
  context, filters).
* **Fault injection (tests only).** Controller and inverse take
  ``fault_drop_fraction``, ``fault_delay_ms`` and ``fault_seed``
  (:class:`FaultInjector`; default off): they drop that fraction of their
  answers (seeded draws) and/or hold each answer that long before
  publishing, without blocking their callbacks. Diagnostics then carry
  ``fault_dropped``, ``fault_delayed`` and ``fault_max_in_flight``.
* **Diagnostics** (the contract's choice):
  ``diagnostic_msgs/DiagnosticArray`` on ``diagnostics``, one
  ``DiagnosticStatus`` per node, ``hardware_id`` = the node's package (or the
  hardware it bridges), ``values[role]`` = its role in the contract (:data:`ROLES`),
  ``name`` = the node's fully qualified name, ``message`` ``waiting``,
  ``running`` or ``complete``, ``values`` string key/values. The plant publishes, about once
  a second and once at the end (``complete`` = ``true``): ``mode``,
  ``loop_rate_hz``, ``dt_s``, ``steps``, ``achieved_rate_hz``, ``rtt_p50_ms``,
  ``rtt_p99_ms``, ``rtt_max_ms``, ``rtt_max_at_s`` (when the worst round trip ended, s
  after the loop's first step), ``step_gap_max_ms`` and ``step_gap_max_at_s`` (the loop's
  longest stall: the longest interval between two steps, and when it ended), ``stale``,
  ``stale_fraction``, ``fallback``,
  ``commands``, ``dropped``, ``late``, ``resent``, ``interrupted``,
  ``installation_ratio``, ``road``, ``speed_m_per_s``, ``seed``, and
  ``published:<topic>`` (resolved topic name) for each of its topics.
  ``stale`` counts the steps taken with a current that does not answer the
  sample just before (realtime: late or missing; both modes: fail-safe
  steps), ``fallback`` the fail-safe steps, ``late`` commands that answer no
  awaited sample. The plant logs ``peers matched; running`` when sample 0
  goes out. Controller and inverse publish ``answered``, ``dropped``,
  ``unmatched``, ``bad_output``, ``resets``, ``repeats`` (and the
  ``fault_*`` counts below).
* **Lockstep resends.** A lockstep plant that has no answer after half of
  ``lockstep_timeout_ms`` publishes ``body/velocity`` and ``damper/state`` of
  the same sample again; controller and inverse answer such a repeat from
  their cache (their state is not stepped twice). Readers of a recording
  keep one sample per stamp.
* **Hardware bridge.** It replaces the plant node: publishes the four state
  topics stamped per sample, takes ``damper/current_command``, holds the
  last current and falls back to a fail-safe current on its own watchdog.

QoS
---
Every contract topic is RELIABLE. Publishers keep the last
:data:`PUBLISH_DEPTH` samples with TRANSIENT_LOCAL durability, so a recorder
that joins a moment late still gets the start of a run; the loop's own
subscriptions are VOLATILE, depth :data:`CONTROL_DEPTH` (they only want the
newest); the recorder subscribes TRANSIENT_LOCAL, depth
:data:`RECORD_DEPTH`. ``/clock`` follows the same profile; a best-effort
``/clock`` subscriber (``use_sim_time``) is compatible with it. Nodes composed in
one process talk over :mod:`mr_common.intra_process` while nobody outside listens:
a subscriber from another process that joins in the middle of such a run gets
the samples from the moment it matched, not the history before it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Mapping

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import (AccelStamped, PointStamped, TwistStamped, Vector3Stamped,
                               WrenchStamped)
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

__all__ = ['BODY_VELOCITY', 'DAMPER_STATE', 'FORCE_REQUEST', 'CURRENT_COMMAND',
           'BODY_ACCELERATION', 'WHEEL_LOAD', 'CLOCK', 'DIAGNOSTICS', 'type_name', 'Topic',
           'TOPICS', 'TOPIC_BY_NAME', 'PLANT_TOPICS', 'PUBLISH_DEPTH', 'CONTROL_DEPTH',
           'RECORD_DEPTH', 'publisher_qos', 'control_qos', 'record_qos', 'LIMITS',
           'CURRENT_TOLERANCE_A', 'within', 'ROLE_PLANT', 'ROLE_CONTROLLER', 'ROLE_INVERSE',
           'ROLE_RECORDER', 'ROLES', 'SENSOR_BODY_ACCELERATION', 'SENSOR_WHEEL_ACCELERATION',
           'SENSOR_STROKE', 'SENSOR_TOPICS', 'MODAL_VELOCITY', 'MODAL_ACCELERATION',
           'MODAL_TOPICS', 'CORNER_TOPICS', 'full_vehicle_topics', 'full_vehicle_topic',
           'plant_published', 'CONTRACT_TOPIC_NAMES']

BODY_VELOCITY = 'body/velocity'
DAMPER_STATE = 'damper/state'
FORCE_REQUEST = 'damper/force_request'
CURRENT_COMMAND = 'damper/current_command'
BODY_ACCELERATION = 'body/acceleration'
WHEEL_LOAD = 'wheel/dynamic_load'
CLOCK = '/clock'
DIAGNOSTICS = 'diagnostics'
#: Roles a node plays in the contract; diagnostics carry it as ``values[ROLE_KEY]`` so a
#: reader recognises the plant (simulated or a hardware bridge) without knowing its package.
ROLE_PLANT, ROLE_CONTROLLER, ROLE_INVERSE, ROLE_RECORDER = (
    'plant', 'controller', 'inverse', 'recorder')
ROLES = (ROLE_PLANT, ROLE_CONTROLLER, ROLE_INVERSE, ROLE_RECORDER)


def type_name(msg_type: type) -> str:
    """'pkg/msg/Type' of a generated message class (the form MCAP schemas need)."""
    module = msg_type.__module__.split('.')  # e.g. geometry_msgs.msg._twist_stamped
    return f'{module[0]}/msg/{msg_type.__name__}'


@dataclass(frozen=True)
class Topic:
    """One contract topic: relative name, message class, who talks, what the fields mean."""

    name: str
    msg_type: type
    source: str
    sinks: tuple[str, ...]
    fields: str

    @property
    def type_name(self) -> str:
        return type_name(self.msg_type)


TOPICS: tuple[Topic, ...] = (
    Topic(BODY_VELOCITY, TwistStamped, 'plant', ('controller',),
          'twist.linear.z: sprung-mass vertical velocity (m/s, up positive)'),
    Topic(DAMPER_STATE, Vector3Stamped, 'plant', ('controller', 'inverse'),
          'x: stroke (m); y: stroke rate (m/s); z: damper force resisting extension (N)'),
    Topic(FORCE_REQUEST, WrenchStamped, 'controller', ('inverse',),
          'wrench.force.z: desired damper force (N)'),
    Topic(CURRENT_COMMAND, Vector3Stamped, 'inverse or controller', ('plant',),
          'x: coil current (A, in [0, I_max]); y: force it answers (N) or NaN'),
    Topic(BODY_ACCELERATION, AccelStamped, 'plant', ('recorder',),
          'accel.linear.z: sprung-mass vertical acceleration (m/s^2)'),
    Topic(WHEEL_LOAD, WrenchStamped, 'plant', ('recorder',),
          'wrench.force.z: dynamic tyre load k_t (x_w - x_r) (N)'),
    Topic(CLOCK, Clock, 'plant (lockstep)', ('any',), 'clock: simulated time'),
    Topic(DIAGNOSTICS, DiagnosticArray, 'every node', ('recorder',),
          'status[]: one per node; values: loop statistics and drop counters'),
)
TOPIC_BY_NAME: dict[str, Topic] = {t.name: t for t in TOPICS}
#: What a quarter car's recorder records unless told otherwise (its ``topics`` default).
CONTRACT_TOPIC_NAMES: tuple[str, ...] = tuple(t.name for t in TOPICS)
#: Raw sensor values a hardware bridge publishes besides the contract topics, so a recording
#: keeps what was measured (recorded when named in the recorder's ``topics``; not in
#: :data:`TOPICS`, which the simulated plant fills). ``accel.linear.z`` (m/s^2) of the body
#: and wheel accelerometers, ``point.z`` the stroke sensor (m), as converted from its counts.
SENSOR_BODY_ACCELERATION = 'sensors/body_acceleration'
SENSOR_WHEEL_ACCELERATION = 'sensors/wheel_acceleration'
SENSOR_STROKE = 'sensors/stroke'
SENSOR_TOPICS: tuple[Topic, ...] = (
    Topic(SENSOR_BODY_ACCELERATION, AccelStamped, 'plant (hardware bridge)', ('recorder',),
          'accel.linear.z: body accelerometer as measured (m/s^2)'),
    Topic(SENSOR_WHEEL_ACCELERATION, AccelStamped, 'plant (hardware bridge)', ('recorder',),
          'accel.linear.z: wheel accelerometer as measured (m/s^2)'),
    Topic(SENSOR_STROKE, PointStamped, 'plant (hardware bridge)', ('recorder',),
          'point.z: stroke sensor as measured (m)'),
)
TOPIC_BY_NAME.update({topic.name: topic for topic in SENSOR_TOPICS})
#: The topics the plant publishes each sample (in publish order).
PLANT_TOPICS = (BODY_VELOCITY, DAMPER_STATE, BODY_ACCELERATION, WHEEL_LOAD)
#: Full vehicle (docs/architecture.md, section 2): the body's modal rates and accelerations,
#: published by the full-vehicle plant beside every corner's contract topics.
MODAL_VELOCITY = 'body/modal_velocity'
MODAL_ACCELERATION = 'body/modal_acceleration'
MODAL_TOPICS: tuple[Topic, ...] = (
    Topic(MODAL_VELOCITY, TwistStamped, 'plant (full vehicle)', ('controller', 'recorder'),
          'twist.linear.z heave rate (m/s, up), angular.y pitch rate (rad/s, nose up), '
          'angular.x roll rate (rad/s, left side up)'),
    Topic(MODAL_ACCELERATION, AccelStamped, 'plant (full vehicle)', ('recorder',),
          'accel.linear.z heave (m/s^2), angular.y pitch, angular.x roll (rad/s^2)'),
)
#: The contract topics that exist once per wheel corner, as ``<corner>/<name>`` (all but
#: ``/clock`` and ``/diagnostics``, one for the graph: every node reports on the absolute
#: topic, with its corner in the status name, as an aggregator expects).
CORNER_TOPICS: tuple[Topic, ...] = tuple(topic for topic in TOPICS
                                         if topic.name not in (CLOCK, DIAGNOSTICS))


def full_vehicle_topics(corners: tuple[str, ...]) -> dict[str, Topic]:
    """
    Every topic of a full-vehicle graph with these corner namespaces, by (relative) name.

    ``<corner>/<name>`` for each of :data:`CORNER_TOPICS`, then :data:`MODAL_TOPICS`,
    ``/clock`` and ``diagnostics`` (every node's). ``corners`` comes from the full-vehicle
    model (``mr_damper_plant.full_vehicle.CORNERS``), the one list of corner names.
    """
    out = {f'{corner}/{topic.name}': topic for corner in corners for topic in CORNER_TOPICS}
    out.update({topic.name: topic for topic in MODAL_TOPICS})
    out.update({name: TOPIC_BY_NAME[name] for name in (CLOCK, DIAGNOSTICS)})
    return out


def plant_published(names: Iterable[str], known: Mapping[str, Topic],
                    lockstep: bool) -> list[str]:
    """
    Return the names of ``names`` that the node in the plant's role publishes.

    What a plant (or bridge) waits for a recorder of ``names`` on before sample 0 (its
    ``wait_for_subscribers``); ``/clock`` only in lockstep, the one mode that publishes it.
    ``known`` maps each name to its :class:`Topic` (:data:`TOPIC_BY_NAME`, or
    :func:`full_vehicle_topics`).
    """
    return [name for name in names if known[name].source.startswith(ROLE_PLANT)
            and (lockstep or name != CLOCK)]


def full_vehicle_topic(name: str, corners: tuple[str, ...]) -> Topic | None:
    """Return the :class:`Topic` of ``name`` in a full-vehicle graph (None if none)."""
    return full_vehicle_topics(corners).get(name)


#: Samples a publisher keeps for reliable delivery and for a late-joining recorder (1 s at 1 kHz).
PUBLISH_DEPTH = 1000
#: Queue of the loop's own subscriptions.
CONTROL_DEPTH = 10
#: Queue of the recorder's subscriptions.
RECORD_DEPTH = 1000


def publisher_qos() -> QoSProfile:
    """Every contract publisher: reliable, transient local, last :data:`PUBLISH_DEPTH`."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=PUBLISH_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def control_qos() -> QoSProfile:
    """Return the loop's subscription QoS: reliable, volatile, last :data:`CONTROL_DEPTH`."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=CONTROL_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def record_qos(transient_local: bool = True) -> QoSProfile:
    """
    Return the recorder's subscription QoS.

    Reliable, last :data:`RECORD_DEPTH`, transient local (volatile to record a source
    that offers only volatile).
    """
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=RECORD_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if transient_local
                                  else DurabilityPolicy.VOLATILE))


#: Largest magnitude a receiver accepts per quantity; beyond it (or NaN/inf) a message is dropped.
LIMITS: dict[str, float] = {
    'body_velocity_m_per_s': 20.0,
    'stroke_m': 1.0,
    'stroke_rate_m_per_s': 20.0,
    'force_N': 1.0e5,
}
#: Tolerance on the [0, I_max] check of a current command (rounding in a bridge).
CURRENT_TOLERANCE_A = 1e-9


def within(value: float, limit: float) -> bool:
    """Return True for a finite value with |value| <= limit (False for NaN and inf)."""
    return -limit <= value <= limit
