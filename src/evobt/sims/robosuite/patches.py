"""Mends for known faults of robosuite 1.5.2's Tiago, each written down and tested.

robosuite issue #704 (open): Tiago's mobile base cannot be driven. Measured here, as
shipped, a full forward command for 2 s moves it 2 mm and a full turn 2 degrees. Three
causes make that symptom, each mended on the compiled model, nothing else changed:

- :func:`lift_wheels`: the wheel and caster collision shapes rest on the floor, and the
  base is moved by three virtual joints (slide x, slide y, hinge z) of the
  ``NullMobileBase``, so the wheels never roll: they rub. Their collisions are switched
  off; the base still stands on its joints. (2 s forward: 0.002 m -> 1.19 m.)
- :func:`still_air`: the arena sets air (density 1.2) for MuJoCo's fluid model, which
  takes each body as the box of its inertia; Tiago's light links carry inertias of boxes
  a metre wide, so turning the base meets about 350 N m of drag against its actuator's
  600. Density and viscosity are set to 0. (2 s turning: 11 -> 141 degrees.)
- :func:`free_base_joints`: each virtual base joint has a friction loss of 250 against a
  velocity actuator of gain 1000, a dead band in which commands below a third of full
  speed barely move the base (0.3 of full: 9 mm in 2 s). Set to 0, speed follows the
  command.

A fourth fault is worked around where commands are made, not patched: the base
controller (``MobileBaseJointVelocityController.set_goal``) means to turn a command from
the base's current frame into its frame at the start, as its comment says, and turns it
by minus that angle instead, so a "forward" at a heading of 56 degrees goes toward -56.
:func:`evobt.sims.robosuite.tiago.base_command` pre-turns every command to cancel that.
robosuite's pull request #736, after 1.5.2, rewrote this controller's axis logic.
"""

from __future__ import annotations

from typing import Any

WHEEL_GEOMS = (
    "robot0_wheel_right_collision",
    "robot0_wheel_left_collision",
    "robot0_front_right_caster_2",
    "robot0_front_left_caster_2",
    "robot0_back_right_caster_2",
    "robot0_back_left_caster_2",
)
"""The collision shapes of Tiago's wheels and casters that touch the floor at rest."""


def lift_wheels(model: Any) -> None:
    for name in WHEEL_GEOMS:
        geom = model.geom_name2id(name)
        model.geom_contype[geom] = 0
        model.geom_conaffinity[geom] = 0


def still_air(model: Any) -> None:
    model.opt.density = 0.0
    model.opt.viscosity = 0.0


def free_base_joints(model: Any, robot: Any) -> None:
    for joint in robot.robot_model.base_joints:
        model.dof_frictionloss[model.jnt_dofadr[model.joint_name2id(joint)]] = 0.0


def mend_tiago(model: Any, robot: Any) -> None:
    """All three mends, on a model just compiled (robosuite rebuilds it on a hard reset)."""
    lift_wheels(model)
    still_air(model)
    free_base_joints(model, robot)
