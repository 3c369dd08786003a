"""tablegen: the offline first-principles rotor model and the Q-SAM table builder.

Physics lives in pure, vectorized functions (SI units, radians) in the topic modules:
``atmosphere``, ``aircraft``, ``rotor`` (inflow, flapping, loads), ``trim``, ``dynamics``,
``acoustics`` and ``wake``. Command-line front ends live in ``tablegen.commands``.
"""

__version__ = "0.1.0"
