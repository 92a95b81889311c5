"""The kitchen: a one-armed robot, a mug, a plate and a microwave, as plain state.

The mug is on the counter, on the floor, in the hand or in the microwave; the plate in
the cupboard, in the microwave or in the hand; the microwave's door is open or closed.
The hand holds one thing at most, and the microwave holds one thing at most.

The tidy start is the mug on the counter, the plate in the cupboard and the door
closed. At an *untidy* level the episode's stream decides the start, in three draws
before anything else: the mug lies on the floor (``MUG_ON_FLOOR``), the plate is still
in the microwave or in the robot's hand (``PLATE_IN_MICROWAVE``, ``PLATE_IN_HAND``), the
door is open (``DOOR_OPEN``).

A transition returns whether it worked and adds its duration to ``time``. One whose
preconditions do not hold is refused: it changes nothing, draws nothing and takes
``REFUSED_TIME``. Otherwise it draws one number ``p`` from the stream, only at a level
with its fault:

- a grasp (the mug from the counter or the floor, the plate from the microwave) fails
  when ``p < grasp_fail``: the object stays where it was;
- putting the mug into the microwave slips when ``p < slip``: the mug falls to the
  floor, which is the only way (besides an untidy start) it gets there.

Stowing the plate and moving the door never fail.
"""

from __future__ import annotations

from dataclasses import dataclass

from evobt.rng import RandomStream

COUNTER, FLOOR, HAND, MICROWAVE, CUPBOARD = "counter", "floor", "hand", "microwave", "cupboard"

MUG_ON_FLOOR, PLATE_IN_MICROWAVE, PLATE_IN_HAND, DOOR_OPEN = 0.3, 0.3, 0.2, 0.5
"""How often an untidy start has the mug on the floor, the plate left in the microwave or
in the hand (one or the other), and the door open."""

GRASP_TIME, FLOOR_GRASP_TIME, PUT_TIME, DOOR_TIME, REFUSED_TIME = 3.0, 5.0, 3.0, 2.0, 1.0


@dataclass(frozen=True)
class KitchenFaults:
    """How often a grasp fails, how often the mug slips to the floor as it is put into
    the microwave, and whether the start is drawn (untidy) or tidy."""

    grasp_fail: float = 0.0
    slip: float = 0.0
    untidy: bool = False

    @property
    def noise_free(self) -> bool:
        """Every episode is the same: no faults and the tidy start."""
        return self.grasp_fail == 0.0 and self.slip == 0.0 and not self.untidy


class Kitchen:
    """The state of one episode."""

    def __init__(self, faults: KitchenFaults, stream: RandomStream) -> None:
        self.faults, self.stream = faults, stream
        self.mug, self.plate, self.door_open = COUNTER, CUPBOARD, False
        self.time = 0.0
        if faults.untidy:
            if stream.random() < MUG_ON_FLOOR:
                self.mug = FLOOR
            plate = stream.random()
            if plate < PLATE_IN_MICROWAVE:
                self.plate = MICROWAVE
            elif plate < PLATE_IN_MICROWAVE + PLATE_IN_HAND:
                self.plate = HAND
            self.door_open = stream.random() < DOOR_OPEN

    # ----- what holds -----

    @property
    def hand_empty(self) -> bool:
        return HAND not in (self.mug, self.plate)

    @property
    def microwave_empty(self) -> bool:
        return MICROWAVE not in (self.mug, self.plate)

    def task_done(self) -> bool:
        return self.mug == MICROWAVE and not self.door_open

    # ----- what each transition needs -----

    def can_grasp_mug(self, source: str) -> bool:
        return self.mug == source and self.hand_empty

    def can_put_mug_in(self) -> bool:
        return self.mug == HAND and self.door_open and self.microwave_empty

    def can_take_plate(self) -> bool:
        return self.plate == MICROWAVE and self.door_open and self.hand_empty

    def can_stow_plate(self) -> bool:
        return self.plate == HAND

    def can_move_door(self, open_it: bool) -> bool:
        return self.door_open != open_it

    # ----- transitions -----

    def refuse(self) -> bool:
        self.time += REFUSED_TIME
        return False

    def _fails(self, probability: float) -> bool:
        return probability > 0.0 and self.stream.random() < probability

    def grasp_mug(self, source: str) -> bool:
        """Take the mug from ``source`` (the counter or the floor)."""
        if not self.can_grasp_mug(source):
            return self.refuse()
        self.time += GRASP_TIME if source == COUNTER else FLOOR_GRASP_TIME
        if self._fails(self.faults.grasp_fail):
            return False
        self.mug = HAND
        return True

    def put_mug_in(self) -> bool:
        if not self.can_put_mug_in():
            return self.refuse()
        self.time += PUT_TIME
        if self._fails(self.faults.slip):
            self.mug = FLOOR
            return False
        self.mug = MICROWAVE
        return True

    def take_plate(self) -> bool:
        if not self.can_take_plate():
            return self.refuse()
        self.time += GRASP_TIME
        if self._fails(self.faults.grasp_fail):
            return False
        self.plate = HAND
        return True

    def stow_plate(self) -> bool:
        if not self.can_stow_plate():
            return self.refuse()
        self.time += PUT_TIME
        self.plate = CUPBOARD
        return True

    def move_door(self, open_it: bool) -> bool:
        if not self.can_move_door(open_it):
            return self.refuse()
        self.time += DOOR_TIME
        self.door_open = open_it
        return True
