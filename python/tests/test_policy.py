"""The CrowdNav policy adapter: CrowdNav's interface, its observation and action mapping."""

from __future__ import annotations

import sys
import types
from collections import namedtuple
from types import SimpleNamespace

import pytest

import crowdnav_mpc as cm


def joint_state(obs) -> SimpleNamespace:
    """A CrowdNav ``JointState`` look-alike of an environment observation."""
    names = ("px", "py", "vx", "vy", "radius", "gx", "gy", "v_pref", "theta")
    self_state = SimpleNamespace(**dict(zip(names, map(float, obs["robot"]))))
    humans = [SimpleNamespace(**dict(zip(names[:5], map(float, h)))) for h in obs["humans"]]
    return SimpleNamespace(self_state=self_state, human_states=humans)


def test_the_interface_is_crowdnavs():
    policy = cm.MpcPolicy("Ours", gamma=0.1)
    assert (policy.name, policy.trainable, policy.kinematics) == ("Ours", False, "holonomic")
    assert policy.multiagent_training is None and policy.get_model() is None
    policy.set_phase("test")
    policy.set_device("cpu")
    policy.configure(None)
    assert (policy.phase, policy.device) == ("test", "cpu")
    assert cm.MpcPolicy("Ours", "unicycle").kinematics == "unicycle"


@pytest.mark.parametrize("robot,name", [("double-integrator", "Ours"), ("unicycle", "Ours"), ("double-integrator", "ORCA")])
def test_actions_map_to_crowdnavs(robot, name):
    env = cm.CrowdNavEnv(robot)
    obs, _ = env.reset(case=2)
    policy = cm.MpcPolicy(name, robot, gamma=0.1 if name == "Ours" else None)
    policy.time_step = env.time_step
    policy.set_env(SimpleNamespace(global_time=0))
    twin = cm.Controller(name, robot, 0.1 if name == "Ours" else None)
    for _ in range(5):
        action = policy.predict(joint_state(obs))
        d = twin.act(**obs, time_step=env.time_step)
        assert policy.last_decision.action == d.action
        dt = env.time_step
        if d.action.kind == "acceleration":
            vx, vy = obs["robot"][2:4]
            assert action == cm.ActionXY(vx + 0.5 * d.action.x * dt, vy + 0.5 * d.action.y * dt)
        elif d.action.kind == "unicycle":
            assert action == cm.ActionRot(d.action.x, d.action.y * dt)
        else:
            assert d.action.kind == "velocity" and action == cm.ActionXY(d.action.x, d.action.y)
        obs, *_ = env.step(d)
        policy.env.global_time += dt


def test_crowd_sims_action_classes_are_returned_when_it_is_loaded(monkeypatch):
    module = types.ModuleType("crowd_sim.envs.utils.action")
    module.ActionXY = namedtuple("ActionXY", ["vx", "vy"])
    module.ActionRot = namedtuple("ActionRot", ["v", "r"])
    monkeypatch.setitem(sys.modules, "crowd_sim.envs.utils.action", module)
    env = cm.CrowdNavEnv()
    obs, _ = env.reset(case=0)
    policy = cm.MpcPolicy("MPC-DC")
    policy.time_step = env.time_step
    assert isinstance(policy.predict(joint_state(obs)), module.ActionXY)
    mine = namedtuple("Mine", ["vx", "vy"])
    policy = cm.MpcPolicy("MPC-DC", action_xy=mine)
    policy.time_step = env.time_step
    assert isinstance(policy.predict(joint_state(obs)), mine)


def test_configure_reads_an_mpc_section():
    import configparser

    config = configparser.RawConfigParser()
    config.read_string("[mpc]\ncontroller = SCMPC-CBF\nrobot = unicycle\ngamma = 0.12\n")
    policy = cm.MpcPolicy()
    policy.configure(config)
    assert (policy.name, policy.kinematics, policy.controller.gamma) == ("SCMPC-CBF", "unicycle", 0.12)
    config.read_string("[mpc]\ncontroller = PID\n")
    with pytest.raises(cm.InvalidInput, match="unknown controller"):
        policy.configure(config)
