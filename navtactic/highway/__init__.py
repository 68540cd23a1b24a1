"""Tactical level 2: highway-env lanes with continuous actions (scenarios, tactical reward, drivers, evaluation)."""
