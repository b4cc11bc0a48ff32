"""Observed features of each target: explicit numbers from its observed past and its window's, for ψ.

Everything here is legal at test time (observed steps only) and in the target's agent frame (the
stored ``world_to_cell``): lengths in cells, speeds in cells per step. The label stage stores them
as ``observed_features`` (K, F) float32 and ``predict`` computes them for a user's tracks with the
same function (`potential_field.fields.targets.observed_features`, next to the neighbour index it
shares with the neighbours' field). This module is the registry of their columns
(`observed_columns`), light enough for the networks to import. The families, in the stored order
(t_obs observed steps):

- ``step_speeds``: the t_obs - 1 observed step lengths, oldest first (``step_speed_k``: position
  k - 1 -> k);
- ``speed_changes``: the t_obs - 2 differences of consecutive step speeds
  (``speed_change_k`` = step_speed_{k+1} - step_speed_k);
- ``stopped``: 1 when the last observed step is shorter than the stopped threshold (meters per
  step: ``fields.<dataset>.stopped_speed_mps`` x ``data.<dataset>.seconds_per_step``), else 0;
- ``neighbours``: the neighbours within r at the last observed step (the definition of the
  neighbours' field B and of ``neighbour_count``, `potential_field.fields.targets.NeighbourIndex`);
- ``nearest_ahead``: of the nearest of those neighbours ahead (u above the target's u), its distance
  (cells), closing speed (cells per step, > 0 when approaching: the relative velocity of the last
  observed steps along the line between them; a neighbour first seen at the last observed step
  counts as standing) and a present flag; with none ahead: r in cells, 0, 0;
- ``scene_speed``: the median last-step speed of every member of the window present at the last
  two observed steps (the target included).
"""

from collections.abc import Sequence

# Feature families in their stored order (the schema's `model.speed.features` names; a test keeps them equal).
OBSERVED_FAMILIES = ("step_speeds", "speed_changes", "stopped", "neighbours", "nearest_ahead", "scene_speed")


def observed_columns(obs_len: int) -> dict[str, tuple[str, ...]]:
    """The registry: family -> its column names, in the stored order, for ``obs_len`` observed steps."""
    if obs_len < 2:
        raise ValueError(f"observed features need obs_len >= 2, got {obs_len}")
    return {
        "step_speeds": tuple(f"step_speed_{k}" for k in range(1, obs_len)),
        "speed_changes": tuple(f"speed_change_{k}" for k in range(1, obs_len - 1)),
        "stopped": ("stopped",),
        "neighbours": ("neighbour_count",),
        "nearest_ahead": ("ahead_distance", "ahead_closing_speed", "ahead_present"),
        "scene_speed": ("scene_speed",),
    }


def column_names(obs_len: int) -> tuple[str, ...]:
    """All F column names of the stored array, in order."""
    return tuple(name for names in observed_columns(obs_len).values() for name in names)


def column_indices(families: Sequence[str], obs_len: int) -> list[int]:
    """Columns of the stored array that ``families`` select, in stored order."""
    registry = observed_columns(obs_len)
    unknown = [f for f in families if f not in registry]
    if unknown:
        raise ValueError(f"unknown observed feature families {unknown} (known: {', '.join(registry)})")
    names = column_names(obs_len)
    chosen = {name for family in families for name in registry[family]}
    return [i for i, name in enumerate(names) if name in chosen]
