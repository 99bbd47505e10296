"""pendulab — a virtual control lab.

Faithful nonlinear models of the teaching rigs of a control course (Quanser IP02 cart with hanging or
inverted pendulum, Furuta rotary pendulum, 2D ball balancer, DC motor, the textbook cart–pendulum),
controller design from specifications, and simulation with the rigs' non-idealities.
"""

__version__ = "0.1.0"
