"""What a sweep's parameter names set in a scenario: :mod:`phs_blocks.scenario.key_paths`, the
rule ``Scenario.with_values`` shares (errors are :class:`~phs_blocks.core.errors.SweepError`)."""

from __future__ import annotations

from ..scenario.key_paths import Path, Target, candidate_names, format_path, put, resolve

__all__ = ["Path", "Target", "candidate_names", "format_path", "put", "resolve"]
