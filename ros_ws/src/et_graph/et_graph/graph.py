"""The orchestrator library: start the ROS 2 graph's nodes as processes, run episodes, read
the recording back (``Graph``, ``GraphOptions``, ``EpisodeReport``, ``read_recording``).

Every node runs as its own process -- the executables colcon installed, found through the ament
index (``<prefix>/lib/<pkg>/<exe>``, what ``ros2 run`` runs) -- with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and its own ``ROS_DOMAIN_ID``. The command line is
``scripts/run_graph.py`` (``et_graph.run``); robot mode (``et_graph.robots``), replay
(``et_graph.replay``), the benchmarks and the tests build on this.
"""

from __future__ import annotations

import itertools
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from et_agent.contract import SCENARIOS
from et_core.contract import default
from et_core.mocap import POSE_RELIABILITY_CHOICES
from et_core.names import (
    AGENT_STEPS,
    BROADCAST,
    COMM_COST,
    COMM_EVENTS,
    EPISODE_RESULT,
    SERVER_RESET,
    SERVER_SET_GOAL,
    SIM_RESET,
    SIM_SET_GOAL,
    TICK,
    absolute,
    in_namespace,
    peer_cost_topic,
)
from et_ros.main import WATCHDOG_MARK
from et_sim.contract import MODES, SimParameters

from et_graph.bringup import (  # noqa: F401 - REQUEST_BUDGET_S re-exported (replay)
    REQUEST_BUDGET_S,
    node_specs,
    ros_args,
    server_process_name,
    team_namespace,
    team_robots,
)
from et_graph.domains import (
    fresh_domain_id,
    remove_stale_ports,
    unused_participant_id,
    write_participant_profile,
)

DEAF_AFTER_S = 20.0
"""A restarted server not heard broadcasting this long after its restart is restarted again
(its normal resume takes 2-5 s here, up to 10 s on a loaded machine)."""


def executable(package: str, name: str, prefixes: str | None = None) -> str:
    """The installed executable ``name`` of ``package``: ``<prefix>/lib/<package>/<name>`` for
    the first prefix of ``prefixes`` (an ``AMENT_PREFIX_PATH``; this process's by default)
    that has it, as ``ros2 run`` finds it."""
    search = prefixes if prefixes is not None else os.environ.get("AMENT_PREFIX_PATH", "")
    for prefix in filter(None, search.split(os.pathsep)):
        path = Path(prefix) / "lib" / package / name
        if path.exists():
            return str(path)
    raise FileNotFoundError(
        f"no {package}/{name} under AMENT_PREFIX_PATH: build the workspace "
        "(bash scripts/bootstrap.sh) and source scripts/env.sh"
    )


def profile_env(env_script: str | Path) -> dict[str, str]:
    """The environment a ``source``-able script sets up (e.g. scripts/robot_env.sh, the Python
    3.12 robot profile)."""
    result = subprocess.run(
        ["bash", "-c", f"source {env_script} && env -0"], capture_output=True, check=True
    )
    pairs = (item.split("=", 1) for item in result.stdout.decode().split("\0") if "=" in item)
    return dict(pairs)


@dataclass
class EpisodeReport:
    episode: int
    seed: int
    success: bool
    final_distance_m: float
    performance: float
    comm_cost: int
    fields_returned: int
    lost_agents: list[int]
    wall_s: float
    restarts: list[str] = field(default_factory=list)
    """Every node restarted during the episode, with its exit code and the step."""


def _sim(name: str):
    """The simulator's default of ``name`` (``et_sim.contract``): written there only."""
    return default(SimParameters, name)


@dataclass
class GraphOptions:
    """One run of the graph: what runs, how fast, where it records (``run_graph.py``'s flags
    are generated from these fields, so each default is written here only)."""

    task: str = _sim("task")
    """Task config (a registered name or a YAML path) every node loads."""
    policy: str = ""
    """Policy directory (required to start agents)."""
    mode: str = field(default=_sim("mode"), metadata={"choices": MODES})
    """lockstep: the simulator waits for every agent's decision (= offline); realtime: it runs
    on the wall clock and a late decision is late, as on robots."""
    speed: float = _sim("speed")
    """Realtime: multiple of real time."""
    mocap_rate_hz: float = field(default=_sim("mocap_rate_hz"), metadata={"flag": "mocap_rate"})
    """How often the simulator publishes every body's pose, as a mocap server [Hz]."""
    domain_id: int | None = None
    """ROS_DOMAIN_ID of the run (default: one of 100-200 with no Fast DDS shared-memory
    leftovers on this machine, in an order drawn from the process id: ``et_graph.domains``)."""
    record: str | None = None
    """MCAP file the recorder writes (None: no recorder)."""
    log_dir: str = "runs/graph/logs"
    """Where every node's log (and the servers' state files) go."""
    lockstep_timeout_s: float = _sim("lockstep_timeout_s")
    """Lockstep: an agent silent this long (wall) is declared lost; well above the 1 s answer
    budget, so that only a dead agent, not a loaded machine, loses its robot."""
    robot_env_script: str | None = None
    """Run the robot side -- agents, servers, recorder -- in the environment this script sets
    up (scripts/robot_env.sh: the Python 3.12 robot profile, no torch) instead of this
    process's; the simulator (torch, pymunk) stays here."""
    max_restarts: int = 2
    """A server or agent process that dies is restarted up to this many times per run; then
    the run stops (every robot gets a zero command)."""
    failure: str = field(default=_sim("failure"), metadata={"choices": ("config", "disabled")})
    """config: the task's actuator failure; disabled: no robot fails."""
    teams: int = _sim("teams")
    """Teams of N robots, each with its own payload and server, side by side in one world."""
    team_spacing_m: float = _sim("team_spacing_m")
    """Distance between the teams' origins along y [m]."""
    agents_per_process: int = 1
    """Agent nodes per process (one executor); >1 keeps large graphs' process count modest."""
    request_budget_s: float | None = None
    """How long an agent waits for its field answer before acting on what it holds [s]. None:
    0.1 in real time (a decision must fit the 0.25 s period), 1.0 in lockstep (the simulator
    waits for every agent, so a loaded machine must not change the episode)."""
    pose_reliability: str = field(
        default=_sim("pose_reliability"), metadata={"choices": POSE_RELIABILITY_CHOICES}
    )
    """Mocap pose QoS, simulator and servers alike: ``best_effort`` (what vrpn_mocap offers;
    samples may be dropped under load) or ``reliable`` (none lost: lockstep = offline exactly)."""
    scenario: str = field(default=SCENARIOS[0], metadata={"choices": SCENARIOS})
    """client_server: the server serves every robot's fields (the paper's demo); peer_to_peer:
    each agent serves its own robot's fields on its own service, the server only broadcasts b
    and keeps the clock (docs/graph.md, "Peer-to-peer")."""
    extra_sim_params: list[str] = field(default_factory=list)
    """More ``-p name:=value`` arguments for the simulator node (tests)."""


class Graph:
    """The node processes of one run plus the orchestrator's own rclpy node."""

    def __init__(self, options: GraphOptions) -> None:
        self.options = options
        self.domain_id = options.domain_id or fresh_domain_id(seed=os.getpid())
        self.env = dict(os.environ)
        # Loopback only, in our own domain: nothing leaves this machine.
        self.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self.env["ROS_DOMAIN_ID"] = str(self.domain_id)
        self.env.pop("ROS_STATIC_PEERS", None)
        self.env["PYTHONUNBUFFERED"] = "1"
        os.environ.update(
            ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(self.domain_id)
        )
        self.processes: dict[str, subprocess.Popen] = {}
        self.commands: dict[str, list[str]] = {}
        self.envs: dict[str, dict[str, str]] = {}
        self.restart_counts: dict[str, int] = {}
        self.participant_ids: dict[str, int] = {}
        """DDS participant ids given to restarted processes (``_fresh_participant``)."""
        self.restarted_s: dict[str, float] = {}
        """Servers restarted and not yet heard broadcasting: monotonic time of the restart."""
        self.server_teams = {server_process_name(options.teams, t): t for t in range(options.teams)}
        self.logs: dict[str, Path] = {}
        self.expected_exit: set[str] = set()
        self.num_agents = 0
        self.team_reports: dict[int, list[EpisodeReport]] = {}

    # ---- processes ------------------------------------------------------------------------
    def start_process(
        self, name: str, command: list[str], env: dict[str, str] | None = None
    ) -> None:
        """Start one node process ``name`` (logged to ``<log_dir>/<name>.log``, stopped by
        :meth:`stop`) with this graph's ROS environment (own domain id, loopback-only discovery
        unless robot mode widens it)."""
        log_dir = Path(self.options.log_dir)
        log_dir.mkdir(parents=True, exist_ok=True)
        self.logs[name] = log_dir / f"{name}.log"
        self.commands[name] = command
        self.envs[name] = env or self.env
        self._spawn(name, log_mode="w")

    def _spawn(self, name: str, log_mode: str) -> None:
        """(Re)start process ``name`` from its recorded command and environment."""
        self.processes[name] = subprocess.Popen(
            self.commands[name],
            env=self.envs[name],
            stdout=self.logs[name].open(log_mode),
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )

    def team_namespace(self, team: int) -> str:
        return team_namespace(self.options.teams, team)

    def team_robots(self, team: int) -> list[str]:
        return team_robots(self.num_agents, team)

    def start(self) -> None:
        from et_core.config import load_task_config

        o = self.options
        config = load_task_config(o.task)
        self.config = config
        self.num_agents = config.num_agents
        specs = node_specs(o, self.num_agents, config.timing.control_period_s)
        agent_prefixes, agent_env = None, None
        if o.robot_env_script:
            agent_env = profile_env(o.robot_env_script)
            for key in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID", "PYTHONUNBUFFERED"):
                agent_env[key] = self.env[key]
            agent_env.pop("ROS_STATIC_PEERS", None)
            agent_prefixes = agent_env.get("AMENT_PREFIX_PATH", "")
        agents = [spec for spec in specs if spec.package == "et_agent"]
        for spec in specs:
            if spec.package == "et_agent":
                continue
            if spec.process.startswith("server"):
                # A previous run's episode is not ours.
                Path(spec.parameters["state_file"]).unlink(missing_ok=True)
            robot_side = spec.package == "et_server"  # servers and the recorder
            prefixes, env = (agent_prefixes, agent_env) if robot_side else (None, None)
            extra = o.extra_sim_params if spec.process == "sim" else []
            self.start_process(
                spec.process,
                [executable(spec.package, spec.executable, prefixes), *ros_args(spec), *extra],
                env=env,
            )
        if o.agents_per_process <= 1:
            for spec in agents:
                command = [executable("et_agent", "agent_node", agent_prefixes), *ros_args(spec)]
                self.start_process(spec.process, command, env=agent_env)
        else:
            for g in range(0, len(agents), o.agents_per_process):
                group = agents[g : g + o.agents_per_process]
                first = group[0].parameters
                specs_args = []
                for spec in group:
                    p = spec.parameters
                    specs_args += [
                        "--agent",
                        f"{spec.namespace}:{p['agent_index']}:{p['robot_name']}",
                    ]
                self.start_process(
                    f"agents_{g // o.agents_per_process}",
                    [
                        executable("et_agent", "agent_group", agent_prefixes),
                        "--task",
                        o.task,
                        "--policy",
                        first["policy"],
                        "--request-budget-s",
                        str(first["request_budget_s"]),
                        "--stale-after-s",
                        str(first["stale_after_s"]),
                        *specs_args,
                    ],
                    env=agent_env,
                )
        self.init_ros()

    def init_ros(self) -> None:
        """Start the orchestrator's own node (clients, subscriptions); :meth:`start` calls it."""
        import rclpy
        from et_interfaces.msg import (
            CommCost,
            CommEvent,
            EpisodeResult,
            PayloadBroadcast,
            StepTick,
        )
        from et_interfaces.srv import ResetEpisode
        from rclpy.node import Node
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        rclpy.init()
        self.rclpy = rclpy
        self.node = Node("et_orchestrator")
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        # Keyed by (team, episode).
        self.results: dict[tuple[int, int], object] = {}
        self.costs: dict[tuple[int, int], int] = {}
        self.peer_costs: dict[tuple[int, int], dict[int, int]] = {}
        """Peer-to-peer: (team, episode) -> peer -> the peer's episode ledger."""
        self.fields: dict[tuple[int, int], int] = {}
        self.last_tick = (-1, -1)
        self.last_broadcast_s = [0.0] * self.options.teams
        self.server_resets = []
        for team in range(self.options.teams):
            ns = self.team_namespace(team)
            self.node.create_subscription(
                PayloadBroadcast,
                in_namespace(ns, BROADCAST),
                lambda m, t=team: self.last_broadcast_s.__setitem__(t, time.monotonic()),
                reliable,
            )
            self.node.create_subscription(
                EpisodeResult,
                in_namespace(ns, EPISODE_RESULT),
                lambda m, t=team: self.results.__setitem__((t, m.episode), m),
                reliable,
            )
            self.node.create_subscription(
                CommCost,
                in_namespace(ns, COMM_COST),
                lambda m, t=team: self._on_cost(t, m),
                reliable,
            )
            self.node.create_subscription(
                CommEvent,
                in_namespace(ns, COMM_EVENTS),
                lambda m, t=team: self._on_event(t, m),
                reliable,
            )
            if self.options.scenario == "peer_to_peer":
                # No server ledger: C is the sum of what every peer returned (eq. 10).
                for j, robot in enumerate(team_robots(self.num_agents, team)):
                    self.node.create_subscription(
                        CommCost,
                        in_namespace(ns, peer_cost_topic(robot)),
                        lambda m, t=team, peer=j: self._on_peer_cost(t, peer, m),
                        reliable,
                    )
            self.server_resets.append(
                self.node.create_client(ResetEpisode, in_namespace(ns, SERVER_RESET))
            )
        self.node.create_subscription(
            StepTick,
            in_namespace(self.team_namespace(0), TICK),
            lambda m: setattr(self, "last_tick", (m.episode, m.step)),
            reliable,
        )
        self.sim_reset = self.node.create_client(ResetEpisode, absolute(SIM_RESET))
        self.server_reset = self.server_resets[0]

    def _on_cost(self, team: int, msg) -> None:
        key = (team, msg.episode)
        self.costs[key] = max(self.costs.get(key, 0), msg.episode_cost)

    def _on_peer_cost(self, team: int, peer: int, msg) -> None:
        key = (team, msg.episode)
        ledgers = self.peer_costs.setdefault(key, {})
        ledgers[peer] = max(ledgers.get(peer, 0), msg.episode_cost)
        self.costs[key] = sum(ledgers.values())

    def _on_event(self, team: int, msg) -> None:
        if msg.accepted:
            key = (team, msg.episode)
            self.fields[key] = self.fields.get(key, 0) + msg.fields_returned

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.rclpy.spin_once(self.node, timeout_sec=min(0.05, max(end - time.monotonic(), 0)))

    def log_warnings(self) -> list[str]:
        """Every WARN/ERROR line the node processes logged (``<name>: <line>``), for a report
        that says why a run degraded (a missed answer, a snapshot frozen without a pose)."""
        lines = []
        for name, log in self.logs.items():
            if log.exists():
                text = log.read_text(errors="replace").splitlines()
                lines += [f"{name}: {ln}" for ln in text if "[WARN]" in ln or "[ERROR]" in ln]
        return lines

    def failed_processes(self) -> dict[str, int]:
        return {
            name: proc.returncode
            for name, proc in self.processes.items()
            if proc.poll() is not None and name not in self.expected_exit
        }

    def wait_ready(self, timeout_s: float = 90.0) -> None:
        """Until services answer and every agent, server and the recorder are connected."""
        from et_core.tasks import command_spec

        n = self.num_agents
        command = command_spec(self.config)
        deadline = time.monotonic() + timeout_s
        rec = 1 if self.options.record else 0
        count = self.node.count_subscribers
        while time.monotonic() < deadline:
            failed = self.failed_processes()
            if failed:
                raise RuntimeError(
                    f"nodes exited during start-up: {failed}; logs in {self.options.log_dir}"
                )
            # Subscriber counts include the orchestrator's own subscriptions.
            ready = self.sim_reset.service_is_ready()
            for team in range(self.options.teams):
                ns = self.team_namespace(team)
                robots = (
                    self.team_robots(team)
                    if self.options.teams > 1
                    else [f"robot_{i}" for i in range(n)]
                )
                ready = ready and (
                    self.server_resets[team].service_is_ready()
                    and self.node.count_publishers(in_namespace(ns, AGENT_STEPS)) >= n
                    and count(in_namespace(ns, BROADCAST)) >= n + rec + 1
                    and count(in_namespace(ns, TICK)) >= 1 + rec + (1 if team == 0 else 0)
                    and count(in_namespace(ns, AGENT_STEPS)) >= 1 + rec
                    and count(in_namespace(ns, COMM_EVENTS)) >= 1 + rec
                    and count(in_namespace(ns, COMM_COST)) >= 1 + rec
                    and count(in_namespace(ns, EPISODE_RESULT)) >= 1 + rec
                    and all(count(f"/{r}/{command.topic}") >= 1 + rec for r in robots)
                )
            if ready:
                self.spin_for(1.0)  # let the nodes' own matching settle too
                return
            self.spin_for(0.1)
        raise TimeoutError(f"graph not ready after {timeout_s} s; logs in {self.options.log_dir}")

    def call(self, client, request, timeout_s: float = 10.0, resend_after_s: float | None = 2.0):
        """Call a service asynchronously and spin until the answer (or ``timeout_s``).

        Without an answer after ``resend_after_s`` the request is sent again: a service can
        take a request before its reply writer has matched our reply reader (DDS discovery is
        asymmetric) and then drop the reply (ros2/rmw_fastrtps#842), most often on a loaded
        machine. Our services are safe to repeat: the simulator ignores a reset to the episode
        and seed it is already running, a server reset or a goal set twice is set once, and a
        repeated field request is refused, not charged twice. ``None`` sends once.
        """
        futures = [client.call_async(request)]
        start = sent = time.monotonic()
        while not any(f.done() for f in futures):  # a slow first answer is as good as a later
            now = time.monotonic()
            if now - start > timeout_s:
                raise TimeoutError(f"no answer from {client.srv_name} within {timeout_s} s")
            if resend_after_s is not None and now - sent > resend_after_s:
                print(
                    f"run_graph: no answer from {client.srv_name} after {resend_after_s} s: "
                    "sending the request again",
                    file=sys.stderr,
                )
                futures.append(client.call_async(request))
                sent = now
            self.rclpy.spin_once(self.node, timeout_sec=0.05)
        return next(f for f in futures if f.done()).result()

    def run_episode(
        self,
        episode: int,
        seed: int,
        timeout_s: float = 600.0,
        kill_at: tuple[str, int] | None = None,
        on_step: Callable[[int], None] | None = None,
    ) -> EpisodeReport:
        """Run one episode (every team); ``kill_at = (node, step)`` SIGKILLs a node mid-way;
        ``on_step(k)`` is called when the simulator's tick advances, with its newest step k
        (once per step at most; steps that arrive together are passed once, the newest).

        Returns team 0's report; every team's is in ``self.team_reports[episode]``.
        """
        from et_interfaces.srv import ResetEpisode

        start = time.monotonic()
        for client in self.server_resets:
            self.call(client, ResetEpisode.Request(seed=seed, episode=episode))
        self.call(self.sim_reset, ResetEpisode.Request(seed=seed, episode=episode))
        teams = range(self.options.teams)
        seen_step = -1
        restarts: list[str] = []
        while not all((t, episode) in self.results for t in teams):
            if time.monotonic() - start > timeout_s:
                raise TimeoutError(f"episode {episode} did not finish within {timeout_s} s")
            self.restart_dead(restarts, f"step {self.last_tick[1]}")
            if on_step and self.last_tick[0] == episode and self.last_tick[1] > seen_step:
                seen_step = self.last_tick[1]
                on_step(seen_step)
            if kill_at and self.last_tick == (episode, kill_at[1]):
                print(f"run_graph: killing {kill_at[0]} at step {kill_at[1]}", file=sys.stderr)
                self.kill(kill_at[0])
                kill_at = None
            self.rclpy.spin_once(self.node, timeout_sec=0.05)
        self.spin_for(0.3)  # the last cost and event messages
        wall = time.monotonic() - start
        reports = []
        for t in teams:
            result = self.results[(t, episode)]
            reports.append(
                EpisodeReport(
                    episode=episode,
                    seed=seed + t,
                    success=bool(result.success),
                    final_distance_m=result.final_distance_m,
                    performance=result.performance,
                    comm_cost=self.costs.get((t, episode), 0),
                    fields_returned=self.fields.get((t, episode), 0),
                    lost_agents=list(result.lost_agents),
                    wall_s=wall,
                    restarts=list(restarts),
                )
            )
        self.team_reports[episode] = reports
        return reports[0]

    def restart_dead(self, restarts: list[str], when: str) -> None:
        """Restart every server or agent process that died (up to ``max_restarts`` each),
        noting it in ``restarts``; a dead simulator, or one restart too many, ends the run.
        Other processes (the recorder) are not restarted: a new recorder would overwrite its
        file; a killed one is mended with ``et_server.recover``."""
        self._kill_deaf_servers(restarts, when)
        for name, code in self.failed_processes().items():
            if not name.startswith(("sim", "server", "agent")):
                continue
            count = self.restart_counts.get(name, 0)
            if name.startswith("sim") or count >= self.options.max_restarts:
                raise RuntimeError(
                    f"{name} died (exit code {code}) at {when}"
                    + ("" if name.startswith("sim") else f" after {count} restarts")
                    + f"; see {self.logs[name]}"
                )
            self.restart_counts[name] = count + 1
            note = f"{name} died (exit code {code}) at {when}: restarted ({count + 1})"
            note += self._fresh_participant(name)
            print(f"run_graph: {note}", file=sys.stderr)
            restarts.append(note)
            self._spawn(name, log_mode="a")
            if name in self.server_teams:
                self.restarted_s[name] = time.monotonic()

    def _fresh_participant(self, name: str) -> str:
        """Make the next start of ``name`` join DDS as a participant id nobody holds (its own
        Fast DDS profile), not as its dead predecessor, whose shared-memory port the survivors
        still have mapped (``et_graph.domains``); returns the note for the report. A profile
        file the user set is left alone."""
        env = self.envs[name]
        if "FASTRTPS_DEFAULT_PROFILES_FILE" in env and name not in self.participant_ids:
            return ""
        participant_id = unused_participant_id(
            self.domain_id, taken=set(self.participant_ids.values())
        )
        self.participant_ids[name] = participant_id
        profile = Path(self.options.log_dir) / f"{name}.participant{participant_id}.xml"
        write_participant_profile(profile, participant_id)
        self.envs[name] = {**env, "FASTRTPS_DEFAULT_PROFILES_FILE": str(profile.resolve())}
        return f" as DDS participant {participant_id}"

    def _kill_deaf_servers(self, restarts: list[str], when: str) -> None:
        """Kill a restarted server that has not broadcast within ``DEAF_AFTER_S``, so that
        :meth:`restart_dead` starts it once more (counted against ``max_restarts``). After a
        SIGKILL, a new Fast DDS participant on the same machine can stay deaf to its peers'
        shared-memory traffic (eProsima/Fast-DDS#2811; seen here once in about ten server
        crashes: the restarted server never got the simulator's tick)."""
        now = time.monotonic()
        for name, since in list(self.restarted_s.items()):
            if self.last_broadcast_s[self.server_teams[name]] > since:
                del self.restarted_s[name]  # it is heard and it speaks
            elif now - since > DEAF_AFTER_S and self.processes[name].poll() is None:
                del self.restarted_s[name]
                note = f"{name} restarted {now - since:.0f} s before {when} but never broadcast"
                last_lines = self.logs[name].read_text(errors="replace").splitlines()[-3:]
                print(
                    f"run_graph: {note}: killing it to restart it again; its log ended with:\n  "
                    + "\n  ".join(last_lines),
                    file=sys.stderr,
                )
                restarts.append(note)
                self.kill(name, expected=False)

    def set_goal(self, x_m: float, y_m: float) -> None:
        """Move the goal for the following episodes (simulator and every team's server)."""
        from et_interfaces.srv import SetGoal

        clients = [self.node.create_client(SetGoal, absolute(SIM_SET_GOAL))] + [
            self.node.create_client(SetGoal, in_namespace(self.team_namespace(t), SERVER_SET_GOAL))
            for t in range(self.options.teams)
        ]
        for client in clients:
            answer = self.call(client, SetGoal.Request(x_m=x_m, y_m=y_m))
            if not answer.success:
                raise RuntimeError(f"{client.srv_name}: {answer.message}")

    def kill(self, name: str, sig: int = signal.SIGKILL, expected: bool = True) -> None:
        """Kill one node (for failure tests); it is then not counted as a failure, unless
        ``expected`` is False (a crash: the run restarts it)."""
        if expected:
            self.expected_exit.add(name)
        os.killpg(self.processes[name].pid, sig)

    def stop(self, grace_s: float = 10.0) -> dict[str, int]:
        """SIGINT everything, then escalate; returns the exit codes."""
        if getattr(self, "node", None) is not None:
            self.node.destroy_node()
            self.rclpy.try_shutdown()
            self.node = None
        for sig, wait in ((signal.SIGINT, grace_s), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
            alive = [p for p in self.processes.values() if p.poll() is None]
            if not alive:
                break
            for proc in alive:
                try:
                    os.killpg(proc.pid, sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + wait
            while time.monotonic() < deadline and any(p.poll() is None for p in alive):
                time.sleep(0.05)
            if sig != signal.SIGINT and alive:
                names = [n for n, p in self.processes.items() if p in alive]
                print(
                    f"run_graph: escalated to {signal.Signals(sig).name} for {names}",
                    file=sys.stderr,
                )
        self._quote_watchdogs()
        # The ports of nodes that died by SIGKILL stay in /dev/shm; the next graph of this
        # domain must not open them (et_graph.domains).
        remove_stale_ports(self.domain_id)
        return {name: proc.returncode for name, proc in self.processes.items()}

    def _quote_watchdogs(self) -> None:
        """Quote every node's teardown-watchdog line (et_ros.main.TeardownWatchdog): where its
        teardown hung, with the stacks left in its log."""
        for name, log in self.logs.items():
            if not log.exists():
                continue
            for line in log.read_text(errors="replace").splitlines():
                if line.endswith(WATCHDOG_MARK):
                    print(f"run_graph: {name}: {line} in {log}", file=sys.stderr)


def read_recording(path: str | Path) -> dict:
    """Message counts per topic and payload positions per episode, by an independent decoder."""
    from mcap_ros2.reader import read_ros2_messages

    counts: dict[str, int] = {}
    payload: list[tuple[float, float, float]] = []
    episodes: list[tuple[float, int]] = []
    ticks: set[tuple[int, int]] = set()  # (episode, step); a tick may be re-sent
    for item in read_ros2_messages(str(path)):
        topic = item.channel.topic
        counts[topic] = counts.get(topic, 0) + 1
        if topic.endswith("/payload/pose"):
            stamp = item.ros_msg.header.stamp
            position = item.ros_msg.pose.position
            payload.append((stamp.sec + stamp.nanosec * 1e-9, position.x, position.y))
        elif topic == absolute(TICK):
            ticks.add((item.ros_msg.episode, item.ros_msg.step))
            if item.ros_msg.step == 0:
                stamp = item.ros_msg.header.stamp
                episodes.append((stamp.sec + stamp.nanosec * 1e-9, item.ros_msg.episode))
    return {
        "counts": counts,
        "payload": payload,
        "episode_starts": sorted(set(episodes)),
        "tick_steps": sorted(ticks),
    }


def plot_run(
    recording: dict,
    goal: tuple[float, float] | None,
    png: str | Path,
    reports: list[EpisodeReport],
    success_radius_m: float,
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    starts = sorted(recording["episode_starts"]) + [(float("inf"), -1)]
    fig, ax = plt.subplots(figsize=(7, 4))
    for (t0, episode), (t1, _) in itertools.pairwise(starts):
        path = [(x, y) for t, x, y in recording["payload"] if t0 - 1e-6 <= t < t1 - 1e-6]
        if path:
            xs, ys = zip(*path)
            ok = next((r.success for r in reports if r.episode == episode), None)
            ax.plot(xs, ys, lw=1.5, label=f"episode {episode} ({'success' if ok else 'failure'})")
    if goal is not None:  # None: each episode draws its own (transport)
        ax.add_patch(
            plt.Circle(
                tuple(goal),
                success_radius_m,
                color="tab:green",
                alpha=0.2,
                label=f"goal ({success_radius_m} m)",
            )
        )
        ax.plot(*goal, "g*", ms=12)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    ax.set_title("payload from the recorded mocap stream")
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(png, dpi=120)
    plt.close(fig)
