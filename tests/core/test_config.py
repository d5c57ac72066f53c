"""Task configs: the real YAMLs load; malformed ones fail with an error naming the key."""

from __future__ import annotations

import subprocess
import sys

import pytest
import yaml
from et_core.config import SHIPPED_CONFIGS, ConfigError, config_from_dict, load_task_config


def _raw(task: str) -> dict:
    return yaml.safe_load(SHIPPED_CONFIGS[task].read_text())


def test_real_configs_carry_the_paper_values(pushing, transport):
    assert transport.timing.control_period_s == 0.1 and transport.timing.episode_steps == 25
    assert transport.payload.mass_kg == 1.0 and transport.payload.inertia_kgm2 == 4.2e-2
    assert transport.payload.friction_coefficient == 0.3
    assert transport.payload.rotational_friction_nms == 10.0
    assert transport.comm.penalty_lambda == 0.2 and transport.num_agents == 4
    assert pushing.timing.substeps == 5 and pushing.timing.episode_steps == 150
    assert pushing.payload.mass_kg == 4.8 and pushing.robots.mass_kg == 1.1
    assert pushing.contacts.payload_robot_stiffness_npm == 300.0
    assert pushing.contacts.robot_robot_stiffness_npm == 20.0
    assert pushing.comm.penalty_lambda == 0.01 and pushing.success_radius_m == 0.2
    assert pushing.robots.max_speed_mps == 0.2 and pushing.robots.max_turn_rate_radps == 0.5


def test_unknown_key_is_rejected_with_its_name():
    data = _raw("pushing")
    data["payload"]["mas_kg"] = 4.8
    with pytest.raises(ConfigError, match=r"payload\.mas_kg: unknown key"):
        config_from_dict(data)


def test_top_level_unknown_key():
    data = _raw("transport")
    data["learning_rate"] = 0.1
    with pytest.raises(ConfigError, match=r"^learning_rate: unknown key"):
        config_from_dict(data)


def test_missing_key_is_named():
    data = _raw("pushing")
    del data["contacts"]["robot_robot_stiffness_npm"]
    with pytest.raises(ConfigError, match=r"contacts\.robot_robot_stiffness_npm: missing"):
        config_from_dict(data)


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("payload.mass_kg", -1.0, r"payload\.mass_kg: must be a finite number > 0"),
        ("payload.mass_kg", "heavy", r"payload\.mass_kg: must be a number"),
        ("timing.dynamics_dt_s", 0.07, r"timing\.dynamics_dt_s: control_period_s"),
        ("timing.episode_steps", 1.5, r"timing\.episode_steps: must be an integer"),
        ("failure.robot", 3, r"failure\.robot: must be a robot index"),
        ("robots.initial_yaws_rad", [0.0, 0.0], r"robots\.initial_yaws_rad: needs 3 entries"),
        ("failure.enabled", "yes", r"failure\.enabled: must be true or false"),
    ],
)
def test_invalid_values_are_named(key, value, message):
    with pytest.raises(ConfigError, match=message):
        load_task_config("pushing", {key: value})


def test_wrong_task_name():
    data = _raw("pushing")
    data["task"] = "juggling"
    with pytest.raises(ConfigError, match=r"task: must be one of transport, pushing"):
        config_from_dict(data)


def test_overrides_shrink_the_real_config():
    config = load_task_config("pushing", {"timing.episode_steps": 10})
    assert config.timing.episode_steps == 10
    with pytest.raises(ConfigError, match="unknown key"):
        load_task_config("pushing", {"timing.episode_step": 10})


def test_missing_file_is_reported(tmp_path):
    with pytest.raises(ConfigError, match="unknown task"):
        load_task_config(tmp_path / "nope.yaml")


def test_the_task_registry_covers_every_task_folder():
    from et_core.config import TASKS_DIR
    from et_core.tasks import TASKS, heuristic_for, make_env

    assert set(TASKS) == {path.parent.name for path in TASKS_DIR.glob("*/__init__.py")}
    for name, path in SHIPPED_CONFIGS.items():  # every shipped config is in its task's folder
        assert load_task_config(name).task == path.parent.name, path
    for name, task in TASKS.items():
        assert SHIPPED_CONFIGS[name] == TASKS_DIR / name / f"{name}.yaml"  # its paper setting
        assert type(load_task_config(name)) is task.config_class
        env = make_env(name, 2)
        assert type(env) is task.env_class
        actions = heuristic_for(env)(env.reset([0, 1]), env)
        assert actions.shape == (2, env.num_agents, env.action_dim)


def test_configs_and_the_registry_import_without_torch():
    """The robot profile (no torch) loads task configs and pushing's observation code."""
    code = (
        "import sys; sys.modules['torch'] = None\n"
        "import et_core.tasks, et_core.tasks.pushing.estimate, et_core.tasks.pushing.fields\n"
        "from et_core.config import load_task_config\n"
        "for name in ('transport', 'pushing', 'pushing-dr'): load_task_config(name)\n"
        "print('ok')\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "ok"
