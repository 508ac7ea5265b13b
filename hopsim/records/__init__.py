"""Typed records (the mission and hop record schema), below every stage: mission, batch and report read it."""
