"""The Intelligent Primitive Driver (IPD): JAUS component 99 for assisted stair climbing.

This package imports none of its subpackages: the domain core (profile, frames, filters, stair
geometry, fuzzy sets) sits at the bottom, ``ipd.hardware`` and ``ipd.trees`` above it, the
service, runner, replay and CLI on top.
"""

__version__ = "0.1.0"
