"""Exact SI values of the few non-SI units the physics core names.

The core is SI throughout; unit conversion of user input and output lives at
the edges (:mod:`athena_ros.units`, built on pint).  These constants exist only
so that the model's documented defaults (model.md §7 steel, default sticking
velocity) can be written as the spec writes them.  They are exact by
definition (NIST SP 811).  :data:`NS` is the scale of time stamps: ROS stamps, bag log times and the
twin's clock are integer nanoseconds.
"""

FOOT = 0.3048  # m
INCH = 0.0254  # m
POUND_MASS = 0.45359237  # kg
STANDARD_GRAVITY = 9.80665  # m/s²
POUND_FORCE = POUND_MASS * STANDARD_GRAVITY  # N
PSI = POUND_FORCE / INCH**2  # Pa
MINUTE = 60.0  # s

#: Nanoseconds per second (stamps are integer ns).
NS = 1_000_000_000
