"""Tactical level 2: highway-env lanes with continuous actions (scenarios, tactical reward, drivers, evaluation).

Importing it registers navtactic's environment ids with gymnasium (:func:`~navtactic.highway.scenarios.register`):
``gymnasium.make("navtactic/highway-fast-v0")`` is the ``highway-fast`` scenario."""

from navtactic.highway.scenarios import register as _register

_register()
