"""Slots of the run's accumulator vector ``acc`` (float64, length :data:`ACC_SIZE`):
volumes booked so far, the energy fed in, and the measures the time loop carries from
one step to the next."""

ACC_OUTFLOW = 0
ACC_INFLOW = 1
ACC_ENTRAINED = 2
ACC_ENERGY_IN = 3
ACC_PEAK_SPEED = 4
ACC_COURANT = 5
ACC_KINETIC = 6
ACC_LAMBDA = 7
ACC_MAX_SPEED = 8
ACC_STILL_STEPS = 9
ACC_PEAK_KINETIC = 10
ACC_THICK_SPEED = 11
ACC_MECHANICAL = 12
ACC_SIZE = 13
