"""The main job's ROS side: one client node that plans, resets, sets controller gains, records.

The recorder subscribes to the recorded topics with ``raw=True`` (the CDR bytes go straight into
the MCAP file, nothing is decoded on the hot path) and a deep reliable queue. The job waits for
simulated time, never for wall-clock windows: an impact is reset paused, then run in chunks of
:data:`RUN_CHUNK` [s] of sim time (``/impact_sim/run``), each only once every recorded topic
has delivered its end — so a recorder starved by a loaded machine falls behind by at most one
chunk (fewer steps than the simulator's publishers keep) and loses nothing; the run is only
slower. A wait that sees no progress for :data:`STALL_LIMIT` [s] is an error that names what
it waited for.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from typing import Any

from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from impact_bringup.graph.recorded import RECORDED_TOPICS, cdr_header_stamp_ns, relative
from impact_interfaces.srv import PlanImpact, ResetSimulation, RunSimulation

RECORD_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=5000, reliability=ReliabilityPolicy.RELIABLE
)
#: As robot_state_publisher offers /robot_description: the last message kept for late joiners.
LATCHED_QOS = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)


#: Sim time [s] run at once while recording: 50 steps of 1 ms, half of what the simulator's
#: publishers keep for a reliable reader that falls behind (simulator_params.OUTPUT_QOS).
RUN_CHUNK = 0.05
#: Wall seconds without any progress after which a wait for the suite is an error.
STALL_LIMIT = 120.0

#: Seconds after which an unanswered idempotent request (/plan_impact) is sent again.
RETRY_PERIOD = 2.0
#: How often [s] a wait for the suite calls its health check.
CHECK_PERIOD = 0.1
#: A stamp no message has [ns]: nothing is waited for.
NEVER = 2**63


class SuiteError(RuntimeError):
    """A node did not answer, refused a request, or died."""


class NodeDiedError(SuiteError):
    """A node process of the suite has exited; the message names it, its exit code and log."""


def wait_for_answer(
    future: Future,
    timeout: float,
    what: str,
    *,
    resend: Callable[[], Future] | None = None,
    retry_period: float = RETRY_PERIOD,
    check: Callable[[], None] | None = None,
) -> Any:
    """The result of ``future`` within ``timeout`` [s], else SuiteError.

    With ``resend`` (only for idempotent requests) the request is sent again every
    ``retry_period`` [s] while unanswered, and the first answer to any copy counts: a request
    sent before a restarted server's reader matched is lost without an error (DDS still lists
    the dead server's endpoints for its lease, so ``service_is_ready`` is already true).
    ``check`` is called every :data:`CHECK_PERIOD` [s] while waiting; it raises to give up early
    (e.g. SuiteError when a node process has died).
    """
    deadline = time.monotonic() + timeout
    check_at = time.monotonic() + CHECK_PERIOD
    answered = threading.Event()  # set by the executor's thread when a copy is answered
    futures = [future]
    future.add_done_callback(lambda _f: answered.set())
    resend_at = time.monotonic() + retry_period
    try:
        while not (done := [f for f in futures if f.done()]):
            now = time.monotonic()
            if now > deadline:
                raise SuiteError(f"{what}: no answer within {timeout:.1f} s")
            if check is not None and now >= check_at:
                check()
                check_at = now + CHECK_PERIOD
            if resend is not None and now >= resend_at:
                futures.append(again := resend())
                again.add_done_callback(lambda _f: answered.set())
                resend_at = now + retry_period
            wake = min(deadline, check_at, resend_at if resend is not None else deadline)
            answered.wait(max(0.0, wake - time.monotonic()))
    finally:
        for f in futures:
            if not f.done():
                f.cancel()
    if done[0].exception() is not None:
        raise SuiteError(f"{what}: {done[0].exception()}")
    return done[0].result()


@dataclass
class RecordedMessage:
    """One recorded message: topic, CDR bytes, decoded message, its header stamp [ns]."""

    topic: str
    data: bytes
    msg: Any
    stamp_ns: int


@dataclass
class ImpactWindow:
    """Messages of one impact, from the reset stamp to the end of the window, per topic."""

    start_ns: int
    end_ns: int
    messages: dict[str, list[RecordedMessage]] = field(default_factory=dict)


def _stamp_ns(msg: Any) -> int:
    stamp = msg.header.stamp
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class SuiteClient(Node):
    """Client of the planner, the simulator's reset and the controller's parameters; recorder."""

    def __init__(self, **node_kwargs: Any) -> None:
        super().__init__("impact_main", **node_kwargs)
        self._buffer: list[tuple[str, bytes]] = []
        self._recording = False
        self._latest_ns: dict[str, int] = dict.fromkeys(RECORDED_TOPICS, -1)
        #: The stamp :meth:`wait_until_recorded` waits for [ns]; a message stamped at or after
        #: it sets ``_reached`` (the waiting thread sleeps until then, not polling).
        self._wanted_ns = NEVER
        self._reached = threading.Event()
        self._clock_ns = 0
        self._clock_event = threading.Condition()
        for topic in RECORDED_TOPICS:
            self.create_subscription(
                RECORDED_TOPICS[topic][1],
                relative(topic),
                self._recorder(topic),
                RECORD_QOS,
                raw=True,
            )
        self.create_subscription(Clock, "/clock", self._on_clock, 10)
        #: CDR bytes of the simulator's latest /robot_description (None until it arrives).
        self.robot_description: bytes | None = None
        self.create_subscription(
            String, "robot_description", self._on_description, LATCHED_QOS, raw=True
        )
        self.plan_client = self.create_client(PlanImpact, "plan_impact")
        self.reset_client = self.create_client(ResetSimulation, "impact_sim/reset")
        self.run_client = self.create_client(RunSimulation, "impact_sim/run")
        self.controller_params = AsyncParameterClient(self, "impact_controller")
        #: Called while waiting for the suite; raises (SuiteError) to stop waiting, e.g. when a
        #: node process died. None: wait out the timeouts.
        self.health_check: Callable[[], None] | None = None

    # --- recording ------------------------------------------------------------------------
    def _recorder(self, topic: str) -> Callable[[bytes], None]:
        buffer = self._buffer
        latest = self._latest_ns

        def store(data: bytes) -> None:
            if self._recording:
                buffer.append((topic, data))
                stamp = latest[topic] = cdr_header_stamp_ns(data)
                if stamp >= self._wanted_ns:
                    self._reached.set()

        return store

    def _on_clock(self, msg: Clock) -> None:
        with self._clock_event:
            self._clock_ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
            self._clock_event.notify_all()

    def _on_description(self, data: bytes) -> None:
        self.robot_description = data

    def wait_for_robot_description(self, timeout: float = 10.0) -> bytes:
        """The CDR bytes of /robot_description (latched by the simulator); SuiteError if none."""
        deadline = time.monotonic() + timeout
        while self.robot_description is None:
            if self.health_check is not None:
                self.health_check()
            if time.monotonic() > deadline:
                raise SuiteError(f"no /robot_description within {timeout:.0f} s")
            time.sleep(0.01)
        return self.robot_description

    def sim_time_ns(self) -> int:
        """Latest /clock [ns]."""
        return self._clock_ns

    def wait_for_sim_time(self, target_ns: int, timeout: float) -> bool:
        """Block until /clock reaches ``target_ns`` or ``timeout`` [s] of wall time passes."""
        deadline = time.monotonic() + timeout
        with self._clock_event:
            while self._clock_ns < target_ns:
                if self.health_check is not None:
                    self.health_check()
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return False
                self._clock_event.wait(min(remaining, CHECK_PERIOD))
        return True

    def start_recording(self) -> None:
        """Drop what was buffered and start keeping messages."""
        self._buffer.clear()
        for topic in self._latest_ns:
            self._latest_ns[topic] = -1
        self._recording = True

    def wait_until_recorded(self, end_ns: int, stall_limit: float = STALL_LIMIT) -> list[str]:
        """Wait until every recorded topic delivered a message stamped ≥ ``end_ns``, however
        long that takes while messages keep coming.

        Returns the topics that had not when nothing new came for ``stall_limit`` [s] (e.g. a
        node that died); the health check may raise first.
        """
        last = dict(self._latest_ns)
        stalled_since = time.monotonic()
        check_at = stalled_since + CHECK_PERIOD
        self._wanted_ns = end_ns
        try:
            while True:
                self._reached.clear()  # before reading: a message after this sets it again
                latest = dict(self._latest_ns)
                behind = [t for t, ns in latest.items() if ns < end_ns]
                now = time.monotonic()
                if not behind:
                    return []
                if latest != last:
                    last, stalled_since = latest, now
                elif now - stalled_since > stall_limit:
                    return behind
                if now >= check_at:
                    if self.health_check is not None:
                        self.health_check()
                    check_at = now + CHECK_PERIOD
                # woken by a message stamped >= end_ns, or to check for a stall or the health
                self._reached.wait(max(0.0, check_at - time.monotonic()))
        finally:
            self._wanted_ns = NEVER

    def stop_recording(self) -> list[tuple[str, bytes]]:
        """Stop keeping messages; return (and forget) what was kept."""
        self._recording = False
        taken = list(self._buffer)
        self._buffer.clear()
        return taken

    # --- service calls --------------------------------------------------------------------
    def _wait(self, future: Future, timeout: float, what: str, **kwargs: Any) -> Any:
        return wait_for_answer(future, timeout, what, check=self.health_check, **kwargs)

    def wait_for_services(self, timeout: float = 20.0) -> None:
        """Wait until the planner, the reset service and the controller's parameters answer."""
        for client in (self.plan_client, self.reset_client, self.run_client):
            if not client.wait_for_service(timeout_sec=timeout):
                name = client.service_name
                raise SuiteError(f"service {name} not available after {timeout:.0f} s")
        if not self.controller_params.wait_for_services(timeout_sec=timeout):
            raise SuiteError("the controller's parameter services are not available")

    def plan(self, request: PlanImpact.Request, timeout: float = 10.0) -> PlanImpact.Response:
        """Call /plan_impact (idempotent: resent while unanswered); raise SuiteError on failure."""
        send = partial(self.plan_client.call_async, request)
        name = self.plan_client.service_name
        response = self._wait(send(), timeout, name, resend=send)
        if not response.success:
            raise SuiteError(f"{name} refused: {response.message}")
        return response

    def reset(
        self, request: ResetSimulation.Request, timeout: float = 10.0, *, resend: bool = False
    ) -> ResetSimulation.Response:
        """Call /impact_sim/reset; raise SuiteError when it fails.

        With ``resend`` an unanswered request is sent again (the first call after discovery may
        be lost, see :func:`wait_for_answer`); only for resets whose stamp does not matter (the
        warm-up), since a late answer to an earlier copy would name the earlier reset's stamp.
        """
        send = partial(self.reset_client.call_async, request)
        name = self.reset_client.service_name
        response = self._wait(send(), timeout, name, resend=send if resend else None)
        if not response.success:
            raise SuiteError(f"{name} refused: {response.message}")
        return response

    def run_until(self, until_ns: int, timeout: float = 10.0) -> RunSimulation.Response:
        """Ask the lockstep simulator to run up to sim time ``until_ns`` [ns], then pause."""
        request = RunSimulation.Request(until=until_ns * 1e-9)
        name = self.run_client.service_name
        response = self._wait(self.run_client.call_async(request), timeout, name)
        if not response.success:
            raise SuiteError(f"{name} refused: {response.message}")
        return response

    def set_controller(self, timeout: float = 10.0, **values: Any) -> None:
        """Set controller parameters (h1, h2, kd, torque_limit, ...) and check they were taken."""
        params = [Parameter(name, value=value) for name, value in values.items()]
        send = partial(self.controller_params.set_parameters, params)  # idempotent: resent
        result = self._wait(send(), timeout, "controller parameters", resend=send)
        for name, outcome in zip(values, result.results, strict=True):
            if not outcome.successful:
                raise SuiteError(f"controller refused {name}={values[name]!r}: {outcome.reason}")

    # --- one impact -----------------------------------------------------------------------
    def record_impact(
        self,
        reset: ResetSimulation.Request,
        duration: float,
        stall_limit: float = STALL_LIMIT,
        *,
        resend_reset: bool = False,
        complete: bool = True,
    ) -> ImpactWindow:
        """Reset the simulator (paused) and record ``duration`` [s] of sim time from the reset,
        run in chunks of :data:`RUN_CHUNK` as the recorder keeps up.

        Returns the decoded window: for each recorded topic, its messages whose header stamp is
        within [reset stamp, reset stamp + duration].

        With ``complete=False`` (the warm-up, while discovery may still drop messages) a
        stall ends the window with what was recorded, and a warning.

        Raises:
            SuiteError: a refused request, or no progress for ``stall_limit`` [s] (the message
                names the topics waited for and the sim time reached).
        """
        self.start_recording()
        reset.run_duration = -1.0  # paused at the reset state: this method runs it
        response = self.reset(reset, resend=resend_reset)
        start_ns = _stamp_ns(response)
        end_ns = start_ns + round(duration * 1e9)
        reached = start_ns
        while reached < end_ns:
            reached = min(end_ns, reached + round(RUN_CHUNK * 1e9))
            self.run_until(reached)
            behind = self.wait_until_recorded(reached, stall_limit)
            if not behind:
                continue
            what = (
                f"no progress for {stall_limit:.0f} s: waited for {behind} to reach "
                f"t = {reached / 1e9:.3f} s (sim time {self._clock_ns / 1e9:.3f} s)"
            )
            if complete:
                self.stop_recording()
                raise SuiteError(what)
            self.get_logger().warning(f"window incomplete: {what}")
            break
        raw = self.stop_recording()
        window = ImpactWindow(start_ns, end_ns, {topic: [] for topic in RECORDED_TOPICS})
        seen: set[tuple[str, int]] = set()
        for topic, data in raw:
            msg = deserialize_message(data, RECORDED_TOPICS[topic][1])
            stamp = _stamp_ns(msg)
            # the first of a stamp: a stalled lockstep simulator sends its state again, and the
            # controller answers it again (the simulator steps on the first answer)
            if start_ns <= stamp <= end_ns and (topic, stamp) not in seen:
                seen.add((topic, stamp))
                window.messages[topic].append(RecordedMessage(topic, data, msg, stamp))
        for messages in window.messages.values():
            messages.sort(key=lambda m: m.stamp_ns)
        return window
