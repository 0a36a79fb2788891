"""Rigs and tooling: FMU co-simulation on fmpy, maneuver envelopes, command-line interface."""
