"""The orchestrator: a service request that got no answer is sent again; a bad policy or
config is refused in one line before any node starts."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from et_graph.graph import Graph, GraphOptions

ROOT = Path(__file__).resolve().parents[2]

POLICIES = ROOT / "policies"


@pytest.fixture
def orchestrator(tmp_path):
    """The orchestrator's own node only (no node processes), in its own loopback domain."""
    graph = Graph(GraphOptions(log_dir=str(tmp_path)))
    graph.init_ros()
    yield graph
    graph.stop()


def _service_up_after(graph: Graph, name: str, delay_s: float, served: list) -> None:
    from et_interfaces.srv import SetGoal

    def serve(request, response):
        served.append((request.x_m, request.y_m))
        response.success, response.message = True, "set"
        return response

    def come_up() -> None:
        timer.cancel()
        graph.node.create_service(SetGoal, name, serve)

    timer = graph.node.create_timer(delay_s, come_up)


def test_a_request_without_an_answer_is_sent_again(orchestrator, capsys):
    from et_interfaces.srv import SetGoal

    request = SetGoal.Request(x_m=1.0, y_m=2.0)
    # Sent once before the service exists, a request is lost: no answer, ever.
    served_once: list = []
    _service_up_after(orchestrator, "/orchestrator_test/once", 0.5, served_once)
    client = orchestrator.node.create_client(SetGoal, "/orchestrator_test/once")
    with pytest.raises(TimeoutError, match="no answer from /orchestrator_test/once"):
        orchestrator.call(client, request, timeout_s=2.5, resend_after_s=None)
    assert served_once == []
    # Sent again after 0.5 s without an answer: answered once the service is up.
    served: list = []
    _service_up_after(orchestrator, "/orchestrator_test/again", 1.0, served)
    client = orchestrator.node.create_client(SetGoal, "/orchestrator_test/again")
    answer = orchestrator.call(client, request, timeout_s=10.0, resend_after_s=0.5)
    assert answer.success and answer.message == "set"
    assert served and all(goal == (1.0, 2.0) for goal in served)
    assert "sending the request again" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("make_args", "message"),
    [
        (lambda tmp: ["--policy", str(POLICIES / "transport-event")], "task is 'transport'"),
        (lambda tmp: ["--task", str(_write(tmp / "bad.yaml", "task: ["))], "not valid YAML"),
        (lambda tmp: ["--policy", str(_corrupt_policy(tmp))], "SHA-256 differs"),
    ],
    ids=["wrong-task-policy", "bad-yaml", "corrupted-weights"],
)
def test_a_bad_policy_or_config_is_one_line_and_exit_2(tmp_path, make_args, message):
    result = subprocess.run(
        [
            sys.executable,
            str(ROOT / "scripts" / "run_graph.py"),
            "--episodes",
            "1",
            "--no-record",
            "--out",
            str(tmp_path / "out"),
            *make_args(tmp_path),
        ],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert result.returncode == 2, result.stderr
    assert message in result.stderr and "Traceback" not in result.stderr
    assert result.stderr.startswith("run_graph: ")


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def _corrupt_policy(tmp: Path) -> Path:
    target = tmp / "policy"
    target.mkdir()
    shutil.copy2(POLICIES / "pushing-event" / "policy.json", target / "policy.json")
    (target / "actor.pt").write_bytes(b"garbage")
    return target


def test_run_graph_flags_are_the_graph_options_with_their_defaults(tmp_path):
    """run_graph.py's options come from GraphOptions (one default each, its docstring as
    help), so a flag and the library cannot disagree."""
    import dataclasses

    from et_core.cli import field_docs, options_from_args
    from et_graph.run import make_parser

    parser = make_parser(tmp_path)
    actions = {a.dest: a for a in parser._actions if a.option_strings}
    docs = field_docs(GraphOptions)
    own = ("policy", "record", "log_dir", "extra_sim_params")
    for f in dataclasses.fields(GraphOptions):
        if f.name in own:
            continue
        assert actions[f.name].default == f.default, f.name
        assert docs[f.name] and docs[f.name] in actions[f.name].help, f.name
    args = parser.parse_args(["--mode", "realtime", "--mocap-rate", "60", "--teams", "2"])
    options = options_from_args(
        GraphOptions, args, policy="p", record=None, log_dir="l", extra_sim_params=[]
    )
    assert options == GraphOptions(
        policy="p", mode="realtime", mocap_rate_hz=60.0, teams=2, log_dir="l"
    )
    with pytest.raises(SystemExit):
        parser.parse_args(["--mode", "fast"])


def _run_graph(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "run_graph.py"), *args],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )


def test_a_rerun_into_a_run_folder_is_refused_and_leaves_it_intact(tmp_path):
    """Issue 35: a second run with the same --out used to truncate the first recording; it
    is refused (one line, exit 2, nothing started) unless --overwrite."""
    out = tmp_path / "run"
    (out / "logs").mkdir(parents=True)
    recording = out / "run.mcap"
    recording.write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 64)
    before = recording.read_bytes()
    result = _run_graph("--episodes", "1", "--out", str(out))
    assert result.returncode == 2, result.stderr
    assert "already holds a run (run.mcap, logs)" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and "Traceback" not in result.stderr
    assert recording.read_bytes() == before
    assert sorted(p.name for p in out.iterdir()) == ["logs", "run.mcap"]


@pytest.mark.parametrize("episodes", ["0", "-1"])
def test_a_non_positive_episode_count_is_refused(tmp_path, episodes):
    result = _run_graph("--episodes", episodes, "--out", str(tmp_path / "out"))
    assert result.returncode == 2 and "--episodes must be >= 1" in result.stderr
    assert not (tmp_path / "out").exists()
