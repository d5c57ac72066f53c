"""Workspace smoke tests: colcon install tree, custom interfaces, ROS environment.

Run after `source scripts/env.sh` (scripts/test.sh does this).
"""

import os
from pathlib import Path

import pytest

REPO_ROOT = Path(os.path.abspath(__file__)).parents[1]
INSTALL = REPO_ROOT / "ros_ws" / "install"
PACKAGES = ["et_core", "et_interfaces", "et_ros", "et_sim", "et_server", "et_agent", "et_graph"]


@pytest.mark.parametrize("pkg", PACKAGES)
def test_package_installed(pkg):
    prefix = INSTALL / pkg
    assert prefix.is_dir(), f"colcon did not install {pkg} under {INSTALL}"
    # Marker files written by colcon and by the package itself (ament index).
    assert (prefix / "share" / "colcon-core" / "packages" / pkg).is_file()
    assert (prefix / "share" / pkg / "package.xml").is_file()
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" / pkg).is_file()


@pytest.mark.parametrize("pkg", PACKAGES)
def test_package_in_ament_index(pkg):
    from ament_index_python.packages import get_package_share_directory

    share = Path(get_package_share_directory(pkg))
    assert share.resolve() == (INSTALL / pkg / "share" / pkg).resolve()


@pytest.mark.parametrize("pkg", ["et_core", "et_sim", "et_server", "et_agent"])
def test_python_package_importable(pkg):
    __import__(pkg)


def test_ros_env_is_loopback_only():
    assert os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") == "LOCALHOST"
    assert os.environ.get("ROS_DOMAIN_ID", "0") != "0", "use a non-default ROS_DOMAIN_ID"
    assert not os.environ.get("ROS_STATIC_PEERS")


def _roundtrip(msg):
    from rclpy.serialization import deserialize_message, serialize_message

    data = serialize_message(msg)
    assert isinstance(data, bytes) and data
    out = deserialize_message(data, type(msg))
    assert out == msg
    return out


def _header(frame_id="world"):
    from std_msgs.msg import Header

    h = Header(frame_id=frame_id)
    h.stamp.sec = 12
    h.stamp.nanosec = 345_000_000
    return h


def test_payload_broadcast_roundtrip():
    from et_interfaces.msg import PayloadBroadcast

    assert PayloadBroadcast.get_fields_and_field_types() == {
        "header": "std_msgs/Header",
        "episode": "uint32",
        "step": "uint32",
        "values": "sequence<double>",
        "labels": "sequence<string>",
    }
    msg = PayloadBroadcast(
        header=_header(),
        episode=3,
        step=17,
        values=[0.5, -1.25, 3.0],
        labels=["payload_x_m", "payload_y_m", "payload_theta_rad"],
    )
    out = _roundtrip(msg)
    assert list(out.values) == [0.5, -1.25, 3.0]
    assert out.header.stamp.nanosec == 345_000_000


def test_comm_event_roundtrip():
    from et_interfaces.msg import CommEvent

    assert CommEvent.get_fields_and_field_types() == {
        "header": "std_msgs/Header",
        "episode": "uint32",
        "step": "uint32",
        "requester": "uint8",
        "agent_mask": "sequence<boolean>",
        "field_mask": "sequence<boolean>",
        "fields_returned": "uint32",
        "accepted": "boolean",
        "error": "string",
    }
    msg = CommEvent(
        header=_header(""),
        episode=1,
        step=2,
        requester=3,
        agent_mask=[True, False, True, False],
        field_mask=[True, True, False],
        fields_returned=4,
        accepted=True,
        error="",
    )
    _roundtrip(msg)
    _roundtrip(CommEvent(accepted=False, error="agent_mask has length 3, expected 4"))


def test_comm_cost_roundtrip():
    from et_interfaces.msg import CommCost

    assert CommCost.get_fields_and_field_types() == {
        "header": "std_msgs/Header",
        "episode": "uint32",
        "step": "uint32",
        "step_cost": "uint32",
        "episode_cost": "uint32",
    }
    _roundtrip(CommCost(header=_header(""), episode=5, step=99, step_cost=6, episode_cost=250))


def test_force_command_roundtrip():
    from et_interfaces.msg import ForceCommand

    assert ForceCommand.get_fields_and_field_types() == {
        "header": "std_msgs/Header",
        "force_x_n": "double",
        "force_y_n": "double",
    }
    _roundtrip(ForceCommand(header=_header(), force_x_n=1.5, force_y_n=-0.25))


def test_request_fields_roundtrip():
    from builtin_interfaces.msg import Time
    from et_interfaces.srv import RequestFields

    assert RequestFields.Request.get_fields_and_field_types() == {
        "requester": "uint8",
        "step": "uint32",
        "agent_mask": "sequence<boolean>",
        "field_mask": "sequence<boolean>",
    }
    assert RequestFields.Response.get_fields_and_field_types() == {
        "accepted": "boolean",
        "error": "string",
        "stamp": "builtin_interfaces/Time",
        "step": "uint32",
        "values": "sequence<double>",
        "received": "sequence<boolean>",
        "own_values": "sequence<double>",
    }
    n_agents, n_fields, dims = 2, 2, 4  # e.g. fields: position (2 values), velocity (2 values)
    req = RequestFields.Request(
        requester=0, step=7, agent_mask=[False, True], field_mask=[True, False]
    )
    _roundtrip(req)
    values = [-1.0] * (n_agents * dims)
    values[dims : dims + 2] = [0.3, 0.4]
    resp = RequestFields.Response(
        accepted=True,
        error="",
        stamp=Time(sec=1, nanosec=500),
        step=7,
        values=values,
        received=[False, False, True, False],
    )
    out = _roundtrip(resp)
    assert len(out.values) == n_agents * dims
    assert len(out.received) == n_agents * n_fields


def test_reset_episode_roundtrip():
    from et_interfaces.srv import ResetEpisode

    assert ResetEpisode.Request.get_fields_and_field_types() == {
        "seed": "uint32",
        "episode": "uint32",
    }
    assert ResetEpisode.Response.get_fields_and_field_types() == {
        "success": "boolean",
        "message": "string",
    }
    _roundtrip(ResetEpisode.Request(seed=2**32 - 1, episode=0))
    _roundtrip(ResetEpisode.Response(success=True, message="episode 0, seed 4294967295"))


def test_interfaces_from_workspace():
    import et_interfaces

    # Not resolve(): with --symlink-install the installed files are symlinks into build/.
    path = Path(os.path.abspath(et_interfaces.__file__))
    assert INSTALL / "et_interfaces" in path.parents


def test_request_fields_service_over_loopback():
    """One in-process service call: checks the middleware typesupport of et_interfaces."""
    if os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") != "LOCALHOST":
        pytest.skip("refusing to start DDS without ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST")
    import time

    import rclpy
    from et_interfaces.srv import RequestFields
    from rclpy.executors import SingleThreadedExecutor

    def handle(request, response):
        response.accepted = True
        response.step = request.step
        response.values = [float(i) for i in range(len(request.agent_mask))]
        response.received = list(request.agent_mask)
        return response

    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("et_workspace_test", context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        node.create_service(RequestFields, "/et_workspace_test/request_fields", handle)
        client = node.create_client(RequestFields, "/et_workspace_test/request_fields")
        assert client.wait_for_service(timeout_sec=5.0)
        future = client.call_async(
            RequestFields.Request(requester=1, step=4, agent_mask=[True, False, True])
        )
        deadline = time.monotonic() + 5.0
        while not future.done() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        assert future.done(), "no response within 5 s"
        resp = future.result()
        assert resp.accepted and resp.step == 4
        assert list(resp.values) == [0.0, 1.0, 2.0]
        assert list(resp.received) == [True, False, True]
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


@pytest.mark.parametrize(
    ("venv", "lock"),
    [(".venv", "lock-dev.txt"), (".venv-robot", "lock-robot.txt")],
    ids=["dev", "robot"],
)
def test_each_environment_holds_exactly_its_lock(venv, lock):
    """Every installed distribution is pinned by the lock file the bootstrap installs with
    (regenerate with scripts/lock.sh after changing requirements/*.txt)."""
    import re
    import subprocess

    python = REPO_ROOT / venv / "bin" / "python"
    if not python.exists():
        pytest.skip(f"{venv} is not bootstrapped on this machine")
    frozen = subprocess.run(
        [str(python), "-m", "pip", "freeze", "--exclude-editable", "--disable-pip-version-check"],
        capture_output=True,
        text=True,
        check=True,
        # Without the workspace on the path: our own packages are not dependencies.
        env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"},
    ).stdout

    def pins(text: str) -> set[str]:
        lines = (line.strip() for line in text.splitlines())
        return {
            re.sub(r"\+[A-Za-z0-9.]+$", "", line).lower().replace("_", "-")
            for line in lines
            if line and not line.startswith("#")
        }

    installed = pins(frozen)
    locked = pins((REPO_ROOT / "requirements" / lock).read_text())
    assert installed - locked == set(), "installed but not locked: run scripts/lock.sh"
    assert locked - installed == set(), "locked but not installed: re-run the bootstrap"


# The project speaks of itself by dates, commits and issue numbers, never by the working
# periods its changes were made in (issue 32). The allowed uses are other software's names.
_WORK_PERIOD_WORD = r"(?i)(?<![a-z])session"
_WORK_PERIOD_ALLOWED = (
    'scope="session"',  # pytest's fixture scope
    "start_new_session",  # subprocess.Popen's argument
)


def test_tracked_files_name_dates_commits_and_issues_not_work_periods():
    """No tracked text file or path names the working periods the changes were made in (the
    word of ``_WORK_PERIOD_WORD``, with a number, plural or in a folder name); every occurrence
    outside the allowed names is listed with its file and line. This file holds the pattern
    itself and is not scanned."""
    import re
    import subprocess

    try:
        listed = subprocess.run(
            ["git", "ls-files", "-z"], cwd=REPO_ROOT, capture_output=True, check=True
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    word = re.compile(_WORK_PERIOD_WORD)
    this_file = Path(__file__).resolve().relative_to(REPO_ROOT.resolve()).as_posix()
    found = []
    for name in listed.decode().split("\0"):
        if not name or name == this_file:
            continue
        path = REPO_ROOT / name
        if not path.is_file():
            continue
        data = path.read_bytes()
        if b"\0" in data:
            continue  # binary
        if word.search(name):
            found.append(f"{name}: the path itself")
        for number, line in enumerate(data.decode("utf-8", "replace").splitlines(), 1):
            for allowed in _WORK_PERIOD_ALLOWED:
                line = line.replace(allowed, "")
            if word.search(line):
                found.append(f"{name}:{number}: {line.strip()[:120]}")
    assert not found, "the word outside its allowed uses:\n" + "\n".join(found)
