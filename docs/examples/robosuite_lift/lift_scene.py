# lift_scene.py
"""The lift task in robosuite's own Lift scene: a Panda on its shipped OSC controller.

Runs in robosuite's interpreter, where evobt's `play_in_robosuite` makes `LiftScene` once
and has it score each episode. The leaves are motions: `reach` puts the open hand 8 cm
above the cube, `grasp` comes down and closes, `lift` rises 15 cm, `open` lets go; the
conditions are robosuite's own checks. At 'slippery' a grasp or a lift lets go at the
model's rate (the gripper opens): the stream draws it, physics does the rest.
"""
import numpy as np
from lift_task import LiftTask, lift_fitness

from evobt.engine import Condition, InstantAction
from evobt.sims.robosuite.load import import_robosuite
from evobt.tasks import EpisodeOutcome

robosuite = import_robosuite()
CONTROL_HZ = 20
ABOVE_M, LIFT_M = 0.08, 0.15


class Scene:
    """One episode in the Lift environment, reset with the cube placed from `stream`."""

    def __init__(self, env, slip, stream):
        self.env, self.slip, self.stream = env, slip, stream
        env.placement_initializer.rng = np.random.default_rng(stream.next_u64())
        env.reset()
        self.robot = env.robots[0]
        self.start, self.grip = env.sim.data.time, -1.0

    @property
    def time(self):
        return self.env.sim.data.time - self.start

    def hand(self):
        return np.array(self.env.sim.data.site_xpos[self.robot.eef_site_id["right"]])

    def cube(self):
        return np.array(self.env.sim.data.body_xpos[self.env.cube_body_id])

    def step(self, move=(0.0, 0.0, 0.0)):
        action = np.zeros(self.env.action_dim)
        action[:3], action[-1] = np.clip(np.asarray(move) / 0.025, -1.0, 1.0), self.grip
        self.env.step(action)

    def go(self, target, steps=40, within=0.005):
        for _ in range(steps):
            error = target - self.hand()
            if np.linalg.norm(error) < within:
                return True
            self.step(error)
        return False

    def hold(self, steps):
        for _ in range(steps):
            self.step()

    # the conditions: robosuite's own checks, and where the hand is
    def grasped(self):
        return bool(self.env._check_grasp(gripper=self.robot.gripper, object_geoms=self.env.cube))

    def lifted(self):
        return bool(self.env._check_success())

    def above(self):
        offset = self.hand() - self.cube()
        return bool(np.hypot(offset[0], offset[1]) < 0.015 and 0.04 < offset[2] < 0.2)

    # the actions
    def reach(self):
        self.grip = -1.0
        self.go(self.hand() + [0.0, 0.0, max(0.0, self.cube()[2] + ABOVE_M - self.hand()[2])], 20, 0.01)
        return self.go(self.cube() + [0.0, 0.0, ABOVE_M], 40, 0.01)

    def grasp(self):
        if not self.above() or self.grasped():
            self.hold(1)
            return False
        self.go(self.cube(), 30)
        self.grip = 1.0
        self.hold(10)
        if self.stream.random() < self.slip:
            self.grip = -1.0
            self.hold(6)
        return self.grasped()

    def lift(self):
        if not self.grasped():
            self.hold(1)
            return False
        if self.lifted():
            self.hold(1)
            return True
        top = self.cube() + [0.0, 0.0, LIFT_M]
        self.go((self.hand() + top) / 2, 20)
        if self.stream.random() < self.slip:
            self.grip = -1.0
        self.go(top, 20)
        self.hold(4)
        return self.lifted() and self.grasped()

    def open(self):
        self.grip = -1.0
        self.hold(6)
        return True


class LiftScene(LiftTask):
    """The lift task's leaves as motions of robosuite's Panda (the environment is made once)."""

    name = "lift-in-robosuite"
    env = None

    def reset(self, slip, stream):
        if LiftScene.env is None:
            LiftScene.env = robosuite.make("Lift", robots="Panda", has_renderer=False, has_offscreen_renderer=False,
                                           use_camera_obs=False, ignore_done=True, hard_reset=False,
                                           control_freq=CONTROL_HZ, initialization_noise=None,
                                           seed=0)  # Lift draws its cube's size from this: one size
        return Scene(LiftScene.env, slip, stream)

    def make_behavior(self, token, scene):
        answers = {"hand_above_cube?": scene.above, "cube_grasped?": scene.grasped, "cube_lifted?": scene.lifted}
        return Condition(answers[token]) if token in answers else InstantAction(getattr(scene, token))

    def outcome(self, scene, tree, ticks):
        lifted = scene.lifted() and scene.grasped()
        return EpisodeOutcome(lift_fitness(lifted, scene.time, tree), lifted, scene.time, ticks)
