"""The currently available action set Δ_i of sequential choice (paper Section II, step 7.ii.a)."""

from __future__ import annotations

from collections.abc import Iterable

from sqkf.errors import ConfigError, NoAvailableActionError


def available_actions(action_set: Iterable[int], chosen: Iterable[int], omega: Iterable[int] = (),
                      robot: int | str | None = None) -> tuple[int, ...]:
    """Δ_i = Λ_i − (Λ_i ∩ (Ψ − Ψ∩Ω)), in the order of Λ_i.

    Args:
        action_set: Λ_i, the robot's actions.
        chosen: Ψ, the actions the robots before it chose.
        omega: Ω, the actions several robots may take at once.
        robot: Named in the error message only.

    Raises:
        ConfigError: Λ_i is empty.
        NoAvailableActionError: Δ_i is empty.
    """
    lam = tuple(action_set)
    if not lam:
        raise ConfigError("action set is empty; each robot needs at least one action")
    psi = set(chosen)
    blocked = psi - (psi & set(omega))
    delta = tuple(a for a in lam if a not in blocked)
    if not delta:
        who = "" if robot is None else f" for robot {robot}"
        raise NoAvailableActionError(
            f"no action available{who}: every action in {list(lam)} was already taken by an earlier robot "
            f"({sorted(blocked)}) and is not in Omega ({sorted(set(omega))})"
        )
    return delta
