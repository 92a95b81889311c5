"""Detailed simulators that run the same behavior trees as the state machine."""
