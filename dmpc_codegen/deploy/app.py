"""Assemble one deployed agent: config ──► solvers ──► agent, vehicle, transport ──► runner."""

from __future__ import annotations

import math
import os
import stat
from dataclasses import dataclass, field
from pathlib import Path

from ..agents import make_agent
from ..agents.guard import StaleGuard, guard_after_steps
from ..backends import SolverFactory, solver_factory
from ..config import Config, load_config
from ..errors import OptionError
from ..roles import Role
from .codec import MIN_KEY_BYTES
from .handshake import START_TIMEOUT_S
from .log import JsonLinesLog
from .runner import AgentRunner, RunOptions
from .transport import FaultInjector, ZenohTransport, check_link, parse_drop_window
from ..plants import simulated_vehicle

KEY_FILE_ENV = "DMPC_LINK_KEY_FILE"
"""Environment variable naming the shared link key file (``--key-file`` overrides it)."""


@dataclass
class AgentSpec:
    """What one deployed agent runs with. A refused field raises :class:`OptionError` naming
    the field; the CLI shows it under its flag."""

    role: str
    config_path: str
    algorithm: str | None = None
    backend: str = "compiled"
    solver_dir: str = "generated"
    listen: list[str] = field(default_factory=list)
    peers: list[str] = field(default_factory=list)
    log_path: str | None = None
    drop_windows: list[str] = field(default_factory=list)
    loss_probability: float | None = None
    seed: int | None = None
    start_timeout_s: float = START_TIMEOUT_S
    silence_timeout_s: float | None = None
    guard_after_steps: int | None = None
    no_guard: bool = False
    prefix: str = "dmpc"
    key_file: str | None = None
    vehicle: str = "sim"
    """``sim`` (the project's plant) or ``mavlink:CONNECTION`` (a pymavlink connection)."""
    baud: int | None = None
    """MAVLink serial device: its baud rate (None: the link's default, 921600)."""
    origin: str | None = None
    """``LAT,LON,ALT`` sent to the autopilot as SET_GPS_GLOBAL_ORIGIN (MAVLink vehicles)."""
    deck_height_m: float = 0.0
    pad_lever_arm: str | None = None
    """MAVLink USV: ``X,Y,Z`` (m) of the pad from the autopilot's IMU (body FLU)."""
    autopilot_sysid: int | None = None
    """MAVLink: lock onto this system id's autopilot only (default: the first autopilot)."""
    mavlink_key_file: str | None = None
    """MAVLink 2 signing passphrase file: sign, and refuse unsigned messages."""

    def __post_init__(self):
        """Fields the runner cannot honour are refused here, each naming its field; what needs
        the config is checked by :func:`check_spec`, also before anything is built."""
        _positive_seconds("start_timeout_s", self.start_timeout_s)
        if self.silence_timeout_s is not None:
            _positive_seconds("silence_timeout_s", self.silence_timeout_s)
        if self.seed is not None and not 0 <= self.seed < 2**64:
            raise OptionError("seed", f"must be in [0, 2**64), got {self.seed}")
        if self.loss_probability is not None and not 0.0 <= self.loss_probability <= 1.0:
            raise OptionError("loss_probability", f"must be in [0, 1], got {self.loss_probability}")
        for window in self.drop_windows:
            parse_drop_window(window)
        self._check_vehicle()
        self._check_link()
        self._check_applies()

    def _check_link(self) -> None:
        check_link(self.listen, self.peers, self.prefix)

    def _check_vehicle(self) -> None:
        if self.vehicle != "sim" and not self.vehicle.startswith("mavlink:"):
            raise OptionError("vehicle", f"expected sim or mavlink:CONNECTION, got {self.vehicle!r}")
        if self.vehicle == "mavlink:":
            raise OptionError("vehicle", "mavlink: needs a connection, e.g. mavlink:udpin:0.0.0.0:14540")
        if self.vehicle.startswith("mavlink:"):  # before the solvers are built
            from ..mavlink.link import check_connection, read_signing_key
            check_connection(self.vehicle[len("mavlink:"):], "--vehicle mavlink:")
            read_signing_key(self.mavlink_key_file, "--mavlink-key-file")
        if not math.isfinite(self.deck_height_m):
            raise OptionError("deck_height_m", f"must be a finite height in metres, got "
                              f"{self.deck_height_m}")
        _origin(self.origin)
        _lever_arm(self.pad_lever_arm)


    def _check_applies(self) -> None:
        """A MAVLink option with ``--vehicle sim`` is refused, not silently dropped. (The
        role-specific ones, ``--guard-after`` or ``--silence-timeout``, are not: one command
        line often serves both agents, as in scripts/deploy_loopback.sh.)"""
        if self.vehicle != "sim":
            return
        given = {"origin": self.origin is not None, "deck_height_m": self.deck_height_m != 0.0,
                 "pad_lever_arm": self.pad_lever_arm is not None,
                 "autopilot_sysid": self.autopilot_sysid is not None,
                 "baud": self.baud is not None, "mavlink_key_file": self.mavlink_key_file is not None}
        name = next((name for name, was_given in given.items() if was_given), None)
        if name is not None:
            raise OptionError(name, f"only for a MAVLink vehicle (--vehicle mavlink:CONNECTION), "
                              f"this {self.role} agent has --vehicle sim; got "
                              f"{getattr(self, name)!r}")


@dataclass(frozen=True)
class CheckedSpec:
    """What :func:`check_spec` settled from the spec and its config."""

    config: Config
    algorithm: str
    faults: FaultInjector
    guard_after_steps: int | None
    """None: no guard (the USV, or ``no_guard``)."""
    silence_timeout_s: float
    key: bytes | None
    log_path: str


def check_spec(spec: AgentSpec) -> CheckedSpec:
    """Everything the spec and its config decide, refused (naming the field or key) before
    :func:`build_runner` builds a solver, opens the transport or takes over a vehicle."""
    config = load_config(spec.config_path)
    algorithm = spec.algorithm or config.algorithm
    # The scenario's comms section is the default fault injection; the options override it.
    windows = [parse_drop_window(w) for w in spec.drop_windows] if spec.drop_windows else \
        [(d.start_s, d.duration_s) for d in config.comms.dropouts]
    loss = config.comms.loss_probability if spec.loss_probability is None else spec.loss_probability
    seed = config.seed if spec.seed is None else spec.seed
    # Different streams per role, so the two agents' losses are independent.
    role = Role(spec.role)
    faults = FaultInjector(config.sample_time, windows, loss, seed * 2 + role.index)
    guard = None
    if role.lands and not spec.no_guard:
        guard = guard_after_steps(config, algorithm, spec.guard_after_steps, "guard_after_steps")
    silence = spec.silence_timeout_s
    if silence is None:  # a configured break must not look like a dead UAV
        silence = 5.0 + max((d for _, d in windows), default=0.0)
    log_path = spec.log_path or str(Path("runs") / f"agent_{spec.role}.jsonl")
    # Before the take-over: a bad --log must not leave a MAVLink autopilot in OFFBOARD.
    JsonLinesLog(log_path).check_writable()
    return CheckedSpec(config, algorithm, faults, guard, silence, read_link_key(spec.key_file),
                       log_path)


def _positive_seconds(option: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0):
        raise OptionError(option, f"must be a positive, finite number of seconds, got {value}")


def read_link_key(path: str | None) -> bytes | None:
    """The shared HMAC key: the file's bytes (surrounding whitespace stripped), or None."""
    path = path or os.environ.get(KEY_FILE_ENV) or None
    if path is None:
        return None
    try:
        key = _read_regular_file(path, "key_file").strip()
    except OSError as exc:
        raise OptionError("key_file", f"cannot read {path}: {exc.strerror or exc}") from None
    if len(key) < MIN_KEY_BYTES:
        raise OptionError("key_file", f"{path} holds {len(key)} bytes; a link key needs at "
                          f"least {MIN_KEY_BYTES} (e.g. `openssl rand -hex 32 > {path}`)")
    return key


def _read_regular_file(path: str, option: str) -> bytes:
    """The bytes of the regular file ``path``. Opened non-blocking and checked before reading:
    a FIFO with no writer (or a device) would otherwise block the agent before its
    --start-timeout can run."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise OptionError(option, f"{path} is not a regular file ({_file_kind(mode)})")
        os.set_blocking(fd, True)
        with os.fdopen(fd, "rb", closefd=False) as f:
            return f.read()
    finally:
        os.close(fd)


def _file_kind(mode: int) -> str:
    kinds = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
             (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))
    return next((name for test, name in kinds if test(mode)), "not a file")


def build_runner(spec: AgentSpec) -> AgentRunner:
    checked = check_spec(spec)
    config, algorithm = checked.config, checked.algorithm
    solvers: SolverFactory = solver_factory(spec.backend, config, spec.solver_dir)
    agent = make_agent(spec.role, config, solvers, algorithm, realtime=True)
    guard = None
    if checked.guard_after_steps is not None:
        guard = StaleGuard(config, solvers, algorithm, checked.guard_after_steps,
                           "guard_after_steps")
    options = RunOptions(start_timeout_s=spec.start_timeout_s,
                         silence_timeout_s=checked.silence_timeout_s,
                         live_start_states=spec.vehicle != "sim")
    transport = ZenohTransport(spec.role, spec.listen, spec.peers, checked.faults, spec.prefix)
    meta = {"config_path": spec.config_path, "listen": spec.listen, "peers": spec.peers,
            "drop_windows": checked.faults.windows,
            "loss_probability": checked.faults.loss_probability,
            "guard_after_steps": checked.guard_after_steps}
    vehicle = None
    try:
        vehicle = make_vehicle(spec, config)
        return AgentRunner(spec.role, config, algorithm, spec.backend, agent, vehicle,
                           transport, checked.log_path, options, guard,
                           meta=meta | {"vehicle": spec.vehicle}, key=checked.key)
    except BaseException:
        if vehicle is not None:  # taken over, never run: the hold, not the autopilot's timeout
            vehicle.close("error")
        transport.close()
        raise


def make_vehicle(spec: AgentSpec, config):
    """The agent's vehicle; a MAVLink one is taken over (OFFBOARD) before the handshake."""
    if spec.vehicle == "sim":
        return simulated_vehicle(spec.role, config)
    from ..mavlink.link import MavlinkLink, read_signing_key
    from ..mavlink.vehicle import MavlinkOptions, MavlinkVehicle
    options = MavlinkOptions(start_timeout_s=spec.start_timeout_s,
                             deck_height_m=spec.deck_height_m, origin=_origin(spec.origin),
                             pad_lever_arm_m=_lever_arm(spec.pad_lever_arm))
    baud = {} if spec.baud is None else {"baud": spec.baud}
    link = MavlinkLink(spec.vehicle[len("mavlink:"):], **baud,
                       autopilot_sysid=spec.autopilot_sysid,
                       signing_key=read_signing_key(spec.mavlink_key_file, "--mavlink-key-file"))
    vehicle = MavlinkVehicle(spec.role, config, link, options)
    try:
        vehicle.start()
    except BaseException:
        vehicle.link.close()
        raise
    return vehicle


def _origin(text: str | None) -> tuple[float, float, float] | None:
    if text is None:
        return None
    try:
        lat, lon, alt = (float(v) for v in text.split(","))
    except ValueError:
        raise OptionError("origin", f"expected LAT,LON,ALT (degrees, degrees, metres), got "
                          f"{text!r}") from None
    if not (-90 <= lat <= 90 and -180 <= lon <= 180 and math.isfinite(alt)):
        raise OptionError("origin", f"latitude, longitude or altitude out of range in {text!r}")
    return lat, lon, alt


def _lever_arm(text: str | None) -> tuple[float, float, float] | None:
    if text is None:
        return None
    try:
        arm = tuple(float(v) for v in text.split(","))
    except ValueError:
        arm = ()
    if len(arm) != 3 or not all(math.isfinite(v) and abs(v) <= 100.0 for v in arm):
        raise OptionError("pad_lever_arm", f"expected X,Y,Z (metres, each within ±100), got "
                          f"{text!r}")
    return arm
