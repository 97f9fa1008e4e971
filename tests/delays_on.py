"""Transport delays on every delayed signal, per section of a run's parameters (the tests' one copy):
the gyro's three axes, the pick-off's and the drive's joints, with the cascade's inner loops still
stable (one sample of delay each: the inner loop's 69 deg of phase margin at 613 rad/s lose 35)."""

DELAYS_ON = {
    "gyro": {"delay_samples.r": 3, "delay_samples.e": 2, "delay_samples.d": 1},
    "controller": {"pickoff_delay_samples.azimuth": 1, "pickoff_delay_samples.elevation": 0},
    "plant": {"motor.azimuth.voltage_delay_samples": 0, "motor.elevation.voltage_delay_samples": 1},
}
