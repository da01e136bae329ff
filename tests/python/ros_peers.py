"""Independent ROS 2 peers built on Python `cyclonedds` (Eclipse Cyclone DDS), without ROS.

The IDL types are declared the way rosidl names them on the wire (module `pkg::msg::dds_`,
type `Name_`), topics carry the `rt/` prefix, services use `rq/<name>Request` and
`rr/<name>Reply` with the request header rmw_cyclonedds puts in front of the payload
(client guid + sequence number), which is the mapping our nodes serve by default.
"""

import os
import random
import subprocess
import threading
import time
import types
from dataclasses import dataclass, field

# Cyclone must use loopback unicast in our network namespace (see ROS2_NOTES.md); the
# variable is read when the first participant is created.
os.environ.setdefault(
    "CYCLONEDDS_URI",
    '<CycloneDDS><Domain id="any"><General><Interfaces><NetworkInterface name="lo"/>'
    "</Interfaces><AllowMulticast>false</AllowMulticast></General><Discovery>"
    "<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>32"
    "</MaxAutoParticipantIndex><Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery>"
    "</Domain></CycloneDDS>",
)

from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402
from cyclonedds.idl.types import (  # noqa: E402
    array,
    float64,
    int32,
    int64,
    sequence,
    uint8,
    uint32,
    uint64,
)
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402


# --- messages -------------------------------------------------------------------------


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header = field(default_factory=Header)
    name: sequence[str] = field(default_factory=list)
    position: sequence[float64] = field(default_factory=list)
    velocity: sequence[float64] = field(default_factory=list)
    effort: sequence[float64] = field(default_factory=list)


@dataclass
class Contact(IdlStruct, typename="hoppy_msgs::msg::dds_::Contact_"):
    header: Header = field(default_factory=Header)
    in_contact: bool = False
    normal_force: float64 = 0.0
    event: uint8 = 0
    hop_index: uint32 = 0
    source: uint8 = 0


@dataclass
class MotorVoltage(IdlStruct, typename="hoppy_msgs::msg::dds_::MotorVoltage_"):
    header: Header = field(default_factory=Header)
    name: sequence[str] = field(default_factory=list)
    volts: sequence[float64] = field(default_factory=list)


@dataclass
class HopSummary(IdlStruct, typename="hoppy_msgs::msg::dds_::HopSummary_"):
    header: Header = field(default_factory=Header)
    hop_index: uint32 = 0
    touchdown_stamp: Time = field(default_factory=Time)
    liftoff_stamp: Time = field(default_factory=Time)
    stance_duration: float64 = 0.0
    flight_duration: float64 = 0.0
    apex_height: float64 = 0.0
    touchdown_speed: float64 = 0.0
    liftoff_speed: float64 = 0.0
    mean_speed: float64 = 0.0
    peak_normal_force: float64 = 0.0
    electrical_energy: float64 = 0.0


@dataclass
class Clock(IdlStruct, typename="rosgraph_msgs::msg::dds_::Clock_"):
    clock: Time = field(default_factory=Time)


@dataclass
class KeyValue(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    key: str = ""
    value: str = ""


@dataclass
class DiagnosticStatus(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    level: uint8 = 0
    name: str = ""
    message: str = ""
    hardware_id: str = ""
    values: sequence[KeyValue] = field(default_factory=list)


@dataclass
class DiagnosticArray(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    header: Header = field(default_factory=Header)
    status: sequence[DiagnosticStatus] = field(default_factory=list)


@dataclass
class Bool(IdlStruct, typename="std_msgs::msg::dds_::Bool_"):
    data: bool = False


@dataclass
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str = ""


@dataclass
class ParameterValue(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterValue_"):
    type: uint8 = 0
    bool_value: bool = False
    integer_value: int64 = 0
    double_value: float64 = 0.0
    string_value: str = ""
    byte_array_value: sequence[uint8] = field(default_factory=list)
    bool_array_value: sequence[bool] = field(default_factory=list)
    integer_array_value: sequence[int64] = field(default_factory=list)
    double_array_value: sequence[float64] = field(default_factory=list)
    string_array_value: sequence[str] = field(default_factory=list)


@dataclass
class Parameter(IdlStruct, typename="rcl_interfaces::msg::dds_::Parameter_"):
    name: str = ""
    value: ParameterValue = field(default_factory=ParameterValue)


@dataclass
class SetParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::SetParametersResult_"):
    successful: bool = False
    reason: str = ""


@dataclass
class ListParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::ListParametersResult_"):
    names: sequence[str] = field(default_factory=list)
    prefixes: sequence[str] = field(default_factory=list)


@dataclass
class FloatingPointRange(IdlStruct, typename="rcl_interfaces::msg::dds_::FloatingPointRange_"):
    from_value: float64 = 0.0
    to_value: float64 = 0.0
    step: float64 = 0.0


@dataclass
class IntegerRange(IdlStruct, typename="rcl_interfaces::msg::dds_::IntegerRange_"):
    from_value: int64 = 0
    to_value: int64 = 0
    step: uint64 = 0


@dataclass
class ParameterDescriptor(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterDescriptor_"):
    name: str = ""
    type: uint8 = 0
    description: str = ""
    additional_constraints: str = ""
    read_only: bool = False
    dynamic_typing: bool = False
    floating_point_range: sequence[FloatingPointRange, 1] = field(default_factory=list)
    integer_range: sequence[IntegerRange, 1] = field(default_factory=list)


@dataclass
class ParameterEvent(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterEvent_"):
    stamp: Time = field(default_factory=Time)
    node: str = ""
    new_parameters: sequence[Parameter] = field(default_factory=list)
    changed_parameters: sequence[Parameter] = field(default_factory=list)
    deleted_parameters: sequence[Parameter] = field(default_factory=list)


@dataclass
class Log(IdlStruct, typename="rcl_interfaces::msg::dds_::Log_"):
    stamp: Time = field(default_factory=Time)
    level: uint8 = 0
    name: str = ""
    msg: str = ""
    file: str = ""
    function: str = ""
    line: uint32 = 0


# --- services: request/response with the rmw_cyclonedds header ------------------------


def _srv(name, fields, suffix):
    """An IdlStruct class for `rcl_interfaces/srv/<name>_<suffix>` with the Cyclone header."""
    annotations = {"client_guid": uint64, "sequence_number": int64}
    annotations.update(fields)
    cls = types.new_class(
        f"{name}_{suffix}",
        (IdlStruct,),
        {"typename": f"rcl_interfaces::srv::dds_::{name}_{suffix}_"},
        lambda ns: ns.update({"__annotations__": annotations}),
    )
    return dataclass(cls)


SERVICES = {
    "list_parameters": (
        "ListParameters",
        {"prefixes": sequence[str], "depth": uint64},
        {"result": ListParametersResult},
    ),
    "get_parameters": (
        "GetParameters",
        {"names": sequence[str]},
        {"values": sequence[ParameterValue]},
    ),
    "set_parameters": (
        "SetParameters",
        {"parameters": sequence[Parameter]},
        {"results": sequence[SetParametersResult]},
    ),
    "set_parameters_atomically": (
        "SetParametersAtomically",
        {"parameters": sequence[Parameter]},
        {"result": SetParametersResult},
    ),
    "describe_parameters": (
        "DescribeParameters",
        {"names": sequence[str]},
        {"descriptors": sequence[ParameterDescriptor]},
    ),
    "get_parameter_types": (
        "GetParameterTypes",
        {"names": sequence[str]},
        {"types": sequence[uint8]},
    ),
}

SERVICE_TYPES = {
    service: (_srv(type_name, rq, "Request"), _srv(type_name, rs, "Response"))
    for service, (type_name, rq, rs) in SERVICES.items()
}


# --- QoS ------------------------------------------------------------------------------


def qos(reliable=True, transient_local=False, depth=10):
    return Qos(
        Policy.Reliability.Reliable(duration(seconds=1))
        if reliable
        else Policy.Reliability.BestEffort,
        Policy.Durability.TransientLocal if transient_local else Policy.Durability.Volatile,
        Policy.History.KeepLast(depth),
    )


SENSOR_DATA = qos(reliable=False, depth=5)


# --- helpers --------------------------------------------------------------------------


def participant(domain_id=0):
    return DomainParticipant(domain_id)


def reader(dp, topic, cls, q):
    return DataReader(dp, Topic(dp, topic, cls), qos=q)


def writer(dp, topic, cls, q):
    return DataWriter(dp, Topic(dp, topic, cls), qos=q)


def take_valid(r, n=64):
    """Valid samples only (`take` also returns invalid ones when a writer leaves)."""
    out = []
    for s in r.take(N=n):
        info = getattr(s, "sample_info", None)
        if info is not None and not info.valid_data:
            continue
        out.append(s)
    return out


def collect(r, want, timeout):
    got = []
    deadline = time.monotonic() + timeout
    while len(got) < want and time.monotonic() < deadline:
        got.extend(take_valid(r))
        time.sleep(0.01)
    return got


def collect_until_exit(proc, readers, timeout, settle=0.2):
    """The samples of each reader while `proc` (a Popen) runs, for at most `timeout` s, and
    those that arrive within `settle` s after. Returns ([samples per reader], when the wait for
    the exit ended, `time.monotonic()`)."""
    got = [[] for _ in readers]
    deadline = time.monotonic() + timeout
    while proc.poll() is None and time.monotonic() < deadline:
        for g, r in zip(got, readers):
            g.extend(take_valid(r, 1000))
        time.sleep(0.01)
    ended = time.monotonic()
    time.sleep(settle)
    for g, r in zip(got, readers):
        g.extend(take_valid(r, 1000))
    return got, ended


class ParamClient:
    """Calls a node's parameter services over the raw request/reply topics."""

    def __init__(self, dp, node_fqn):
        self.guid = random.getrandbits(63)
        self.seq = 0
        self.endpoints = {}
        q = qos(reliable=True, depth=10)
        for service, (rq_cls, rs_cls) in SERVICE_TYPES.items():
            w = writer(dp, f"rq{node_fqn}/{service}Request", rq_cls, q)
            r = reader(dp, f"rr{node_fqn}/{service}Reply", rs_cls, q)
            self.endpoints[service] = (rq_cls, w, r)

    def wait_matched(self, timeout=15.0):
        """Waits until every request writer sees the node's request reader and every reply
        reader the node's reply writer (as rclpy's `service_is_ready`): a reply sent before
        the node has matched our reply reader is lost, as the topics are volatile."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if all(
                w.get_matched_subscriptions() and r.get_matched_publications()
                for _, w, r in self.endpoints.values()
            ):
                return True
            time.sleep(0.05)
        return False

    def call(self, service, timeout=5.0, **fields):
        rq_cls, w, r = self.endpoints[service]
        self.seq += 1
        w.write(rq_cls(client_guid=self.guid, sequence_number=self.seq, **fields))
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for s in take_valid(r):
                if s.client_guid == self.guid and s.sequence_number == self.seq:
                    return s
            time.sleep(0.005)
        raise TimeoutError(f"no reply from {service}")


# Every NodeProcess started and not yet stopped: `stop_all` (conftest.py, after each test)
# ends those a failed test left running, which would otherwise talk to the next tests.
_RUNNING = []


def stop_all():
    """Stops every NodeProcess still running; returns how many there were."""
    left = [n for n in _RUNNING if n.proc.poll() is None]
    for n in left:
        n.stop()
    _RUNNING.clear()
    return len(left)


class NodeProcess:
    """One of our binaries, started with `args`, its stdout read line by line."""

    def __init__(self, path, args=(), env=None):
        full_env = dict(os.environ)
        full_env.update(env or {})
        self.proc = subprocess.Popen(
            [str(path), *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=full_env,
        )
        self.lines = []
        self._cv = threading.Condition()
        self._thread = threading.Thread(target=self._pump, daemon=True)
        self._thread.start()
        _RUNNING.append(self)

    def _pump(self):
        for line in self.proc.stdout:
            with self._cv:
                self.lines.append(line.rstrip("\n"))
                self._cv.notify_all()

    def wait_for(self, prefix, timeout=15.0):
        deadline = time.monotonic() + timeout
        with self._cv:
            while True:
                for line in self.lines:
                    if line.startswith(prefix):
                        return line
                left = deadline - time.monotonic()
                if left <= 0 or self.proc.poll() is not None and not self._thread.is_alive():
                    raise TimeoutError(f"no `{prefix}` line; output so far: {self.lines}")
                self._cv.wait(min(left, 0.1))

    def stop(self, sig=None, timeout=10.0):
        if self.proc.poll() is None:
            if sig is None:
                self.proc.terminate()
            else:
                self.proc.send_signal(sig)
        try:
            self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        self._thread.join(2)
        return self.proc.returncode

    def stderr(self):
        return self.proc.stderr.read() if self.proc.stderr else ""
