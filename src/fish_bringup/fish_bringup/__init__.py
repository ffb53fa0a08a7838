"""Bring-up of the fish robot stack: launch, recording, scenarios, plots."""
