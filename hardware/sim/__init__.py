"""The simulated stair world: a robot and a staircase behind the hardware interface."""
