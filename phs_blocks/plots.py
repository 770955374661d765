"""Figures of a run (filled in by the plotting issue)."""

from __future__ import annotations


def run_figures(scenario, result):
    return []
