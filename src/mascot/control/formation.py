"""Formation control with prescribed performance: Eq. (3)-(6), (13), (14) and Lemma 2.

Leader ``i`` asks follower ``j`` to hold ``p_i - p_j = c_ij`` with the transient prescribed
by a performance function ``rho_ij(t)``:

    e_ij    = p_i - p_j - c_ij                                   (3)
    mu_ij   = e_ij^T e_ij,   mu_hat_ij = mu_ij / rho_ij(t)       (4)
    rho_ij  = (rho_0 - rho_inf) exp(-l (t - t_0)) + rho_inf      (5)
    h_ij    = (mu_hat_ij in [0, 1))                              (6)
    eps_ij  = ln(1 / (1 - mu_hat_ij))                            (14)
    u_j     = (K_ij / 2) (eps_ij / rho_ij(t)) e_ij               (13)

(Section IV-E prints the law without the factor 1/2; (13) and the proof of Lemma 2 have it,
and so does this module.) ``eps`` is evaluated as ``log(rho / (rho - mu))`` so that
``mu_hat`` close to 1 keeps its digits. Where ``mu_hat >= 1`` (which Lemma 2 excludes but a
discretisation can cause) the functions raise :class:`~mascot.errors.BarrierViolationError`;
they never return NaN or infinity.

Public API
----------
FormationLaw(leader, follower, offset, rho0, rho_inf, rate, gain, t0, name="")
    One confirmed formation (frozen): ``rho(t)``, ``rho_dot(t)``, ``error``, ``mu``,
    ``mu_hat``, ``epsilon``, ``holds`` (h_ij), ``velocity`` (13), ``admissible`` (mu(t0) <
    rho(t0)) and ``restarted`` (a new funnel, used by the follower-safety policy).
performance(t, law), performance_rate(t, law)
    Eq. (5) and its derivative.
formation_error(p_leader, p_follower, offset)
    Eq. (3).
normalized_error(mu, rho), transformed_error(mu, rho, ...), proposition_h(mu, rho)
    Eq. (4), (14), (6) on scalars.
follower_velocity(law, t, p_leader, p_follower)
    Eq. (13).

All functions are pure and deterministic.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from ..errors import BarrierViolationError

__all__ = [
    "FormationLaw",
    "performance",
    "performance_rate",
    "formation_error",
    "normalized_error",
    "transformed_error",
    "proposition_h",
    "follower_velocity",
    "RESTART_MU_HAT",
]

#: Normalised error at which a re-initialised funnel starts (:meth:`FormationLaw.restarted`).
RESTART_MU_HAT = 0.5


def _finite_pos(name: str, v: float) -> float:
    v = float(v)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"`{name}` must be finite and > 0, got {v!r}")
    return v


@dataclass(frozen=True)
class FormationLaw:
    """A confirmed formation request: the data the leader sends (Section III-B) and ``t0``.

    Parameters
    ----------
    leader, follower
        Agent ids ``i`` (the requester, who moves by Eq. (12)) and ``j`` (who runs (13)).
    offset
        ``c_ij`` of Eq. (3): the follower holds ``p_j = p_i - c_ij``.
    rho0, rho_inf, rate
        ``rho_{ij,t0}``, ``rho_{ij,inf}`` and ``l_ij`` of Eq. (5); ``rho0 > rho_inf > 0``,
        ``rate > 0``.
    gain
        ``K_ij > 0`` of Eq. (13).
    t0
        ``t_0^f``, the confirmation time at which ``rho = rho0``.
    name
        The request's name (for messages only).

    Raises
    ------
    ValueError
        If a parameter is out of range.
    """

    leader: str
    follower: str
    offset: tuple[float, float]
    rho0: float
    rho_inf: float
    rate: float
    gain: float
    t0: float
    name: str = ""

    def __post_init__(self) -> None:
        off = tuple(float(x) for x in self.offset)
        if len(off) != 2 or not all(math.isfinite(x) for x in off):
            raise ValueError(f"`offset` must be two finite numbers, got {self.offset!r}")
        object.__setattr__(self, "offset", off)
        rho0 = _finite_pos("rho0", self.rho0)
        rho_inf = _finite_pos("rho_inf", self.rho_inf)
        if not rho_inf < rho0:
            raise ValueError(f"`rho_inf` must be < `rho0` = {rho0} (Eq. (5)), got {rho_inf}")
        object.__setattr__(self, "rho0", rho0)
        object.__setattr__(self, "rho_inf", rho_inf)
        object.__setattr__(self, "rate", _finite_pos("rate", self.rate))
        object.__setattr__(self, "gain", _finite_pos("gain", self.gain))
        t0 = float(self.t0)
        if not math.isfinite(t0):
            raise ValueError(f"`t0` must be finite, got {self.t0!r}")
        object.__setattr__(self, "t0", t0)
        object.__setattr__(self, "leader", str(self.leader))
        object.__setattr__(self, "follower", str(self.follower))

    # ------------------------------------------------------------------ Eq. (5)

    def rho(self, t: float) -> float:
        """``rho_ij(t)`` of Eq. (5).

        Parameters
        ----------
        t
            Time (s).
        """
        return (self.rho0 - self.rho_inf) * math.exp(
            -self.rate * (float(t) - self.t0)
        ) + self.rho_inf

    def rho_dot(self, t: float) -> float:
        """``d rho_ij / dt`` of Eq. (5) (negative: the funnel shrinks).

        Parameters
        ----------
        t
            Time (s).
        """
        return -self.rate * (self.rho0 - self.rho_inf) * math.exp(-self.rate * (float(t) - self.t0))

    # ------------------------------------------------------------------ Eq. (3), (4), (6), (14)

    def error(self, p_leader: Sequence[float], p_follower: Sequence[float]) -> np.ndarray:
        """``e_ij = p_i - p_j - c_ij`` of Eq. (3).

        Parameters
        ----------
        p_leader, p_follower
            Positions ``p_i`` and ``p_j`` (m).
        """
        return formation_error(p_leader, p_follower, self.offset)

    def mu(self, p_leader: Sequence[float], p_follower: Sequence[float]) -> float:
        """``mu_ij = e_ij^T e_ij`` (Section III-B).

        Parameters
        ----------
        p_leader, p_follower
            Positions ``p_i`` and ``p_j`` (m).
        """
        ex, ey = _err(p_leader, p_follower, self.offset)
        return ex * ex + ey * ey

    def mu_hat(self, t: float, p_leader: Sequence[float], p_follower: Sequence[float]) -> float:
        """``mu_hat_ij = mu_ij / rho_ij(t)`` of Eq. (4).

        Parameters
        ----------
        t
            Time (s).
        p_leader, p_follower
            Positions ``p_i`` and ``p_j`` (m).
        """
        return self.mu(p_leader, p_follower) / self.rho(t)

    def holds(self, t: float, p_leader: Sequence[float], p_follower: Sequence[float]) -> bool:
        """The controllable proposition ``h_ij(t)`` of Eq. (6): ``mu_hat in [0, 1)``.

        Parameters
        ----------
        t
            Time (s).
        p_leader, p_follower
            Positions ``p_i`` and ``p_j`` (m).
        """
        return proposition_h(self.mu(p_leader, p_follower), self.rho(t))

    def admissible(self, p_leader: Sequence[float], p_follower: Sequence[float]) -> bool:
        """``mu_ij(t0) < rho_ij(t0)``, the precondition of Eq. (5) and Lemma 2.

        Parameters
        ----------
        p_leader, p_follower
            Positions ``p_i`` and ``p_j`` (m).
        """
        return self.mu(p_leader, p_follower) < self.rho0

    def epsilon(self, t: float, p_leader: Sequence[float], p_follower: Sequence[float]) -> float:
        """The transformed error ``eps_ij`` of Eq. (14).

        Parameters
        ----------
        t
            Time (s).
        p_leader, p_follower
            Positions ``p_i`` and ``p_j`` (m).

        Raises
        ------
        BarrierViolationError
            If ``mu_hat >= 1`` (Eq. (14) undefined).
        """
        return transformed_error(
            self.mu(p_leader, p_follower),
            self.rho(t),
            leader=self.leader,
            follower=self.follower,
            t=t,
        )

    def velocity(
        self, t: float, p_leader: Sequence[float], p_follower: Sequence[float]
    ) -> np.ndarray:
        """The follower law ``u_j`` of Eq. (13); see :func:`follower_velocity`.

        Parameters
        ----------
        t
            Time (s).
        p_leader, p_follower
            Positions ``p_i`` and ``p_j`` (m).
        """
        return follower_velocity(self, t, p_leader, p_follower)

    def gain_at(self, t: float, mu: float) -> float:
        """The scalar gain ``g = (K/2) eps / rho`` of (13), ``u_j = g e_ij``, at error ``mu``.

        Parameters
        ----------
        t
            Time (s).
        mu
            The squared formation error ``mu_ij = e_ij^T e_ij`` (m^2).

        Raises
        ------
        BarrierViolationError
            If ``mu >= rho(t)``.
        """
        rho = self.rho(t)
        eps = transformed_error(mu, rho, leader=self.leader, follower=self.follower, t=t)
        return 0.5 * self.gain * eps / rho

    def restarted(self, t: float, mu: float, *, mu_hat: float = RESTART_MU_HAT) -> FormationLaw:
        """A new funnel from ``t`` for the current error ``mu``: ``rho0' = max(mu / mu_hat,
        2 rho_inf)``, same ``rho_inf``, rate and gain (see :mod:`mascot.control.safety`).

        Parameters
        ----------
        t
            The new ``t_0`` of Eq. (5) (s).
        mu
            The current squared formation error ``mu_ij`` (m^2).
        mu_hat
            The normalised error of Eq. (4) the new funnel starts at, in ``(0, 1)``.

        Raises
        ------
        ValueError
            If ``mu_hat`` is not in ``(0, 1)``.
        """
        if not 0 < mu_hat < 1:
            raise ValueError(f"`mu_hat` must be in (0, 1), got {mu_hat!r}")
        rho0 = max(float(mu) / mu_hat, 2.0 * self.rho_inf)
        return replace(self, rho0=rho0, t0=float(t))


# --------------------------------------------------------------------------- scalars


def _err(
    p_leader: Sequence[float], p_follower: Sequence[float], offset: Sequence[float]
) -> tuple[float, float]:
    return (
        float(p_leader[0]) - float(p_follower[0]) - float(offset[0]),
        float(p_leader[1]) - float(p_follower[1]) - float(offset[1]),
    )


def performance(t: float, law: FormationLaw) -> float:
    """The performance function ``rho_ij(t)`` of Eq. (5).

    Parameters
    ----------
    t
        Time (s).
    law
        The formation (``rho0``, ``rho_inf``, ``rate``, ``t0``).

    Returns
    -------
    float
        ``(rho0 - rho_inf) exp(-rate (t - t0)) + rho_inf``.
    """
    return law.rho(t)


def performance_rate(t: float, law: FormationLaw) -> float:
    """``d rho_ij / dt`` of Eq. (5): ``-rate (rho0 - rho_inf) exp(-rate (t - t0))``.

    Used in the error dynamics (15) of Lemma 2; negative, since the funnel shrinks.

    Parameters
    ----------
    t
        Time (s).
    law
        The formation (``rho0``, ``rho_inf``, ``rate``, ``t0``).
    """
    return law.rho_dot(t)


def formation_error(
    p_leader: Sequence[float], p_follower: Sequence[float], offset: Sequence[float]
) -> np.ndarray:
    """The relative formation error ``e_ij = p_i - p_j - c_ij`` of Eq. (3).

    Parameters
    ----------
    p_leader, p_follower
        Positions ``p_i`` and ``p_j``.
    offset
        ``c_ij``.

    Returns
    -------
    numpy.ndarray
        Shape ``(2,)``.
    """
    return np.array(_err(p_leader, p_follower, offset))


def normalized_error(mu: float, rho: float) -> float:
    """The normalised formation error ``mu_hat = mu / rho`` of Eq. (4).

    ``h_ij`` of Eq. (6) holds exactly when it lies in ``[0, 1)``.

    Parameters
    ----------
    mu
        The squared formation error ``mu_ij = e_ij^T e_ij`` (m^2).
    rho
        The performance bound ``rho_ij(t) > 0`` of Eq. (5) (m^2).
    """
    return float(mu) / float(rho)


def proposition_h(mu: float, rho: float) -> bool:
    """The controllable proposition ``h_ij`` of Eq. (6): True when ``mu / rho`` is in ``[0, 1)``.

    Compared as ``mu < rho`` (no division), as the output file ``formation.csv`` does.

    Parameters
    ----------
    mu
        The squared formation error ``mu_ij = e_ij^T e_ij`` (m^2).
    rho
        The performance bound ``rho_ij(t) > 0`` of Eq. (5) (m^2).
    """
    return 0.0 <= float(mu) < float(rho)


def transformed_error(
    mu: float, rho: float, *, leader: str = "?", follower: str = "?", t: float = math.nan
) -> float:
    """The transformed error ``eps = ln(1 / (1 - mu_hat))`` of Eq. (14).

    Evaluated as ``log(rho / (rho - mu))``, exact to rounding even for ``mu_hat`` within
    1e-12 of 1.

    Parameters
    ----------
    mu, rho
        ``mu_ij >= 0`` and ``rho_ij(t) > 0``.
    leader, follower, t
        For the error message.

    Raises
    ------
    BarrierViolationError
        If ``mu >= rho`` (``mu_hat >= 1``: Eq. (14) is undefined), with the leader, follower,
        time and ``mu_hat`` in its message.
    """
    mu, rho = float(mu), float(rho)
    gap = rho - mu
    if not gap > 0:
        raise BarrierViolationError(leader, follower, t, mu / rho if rho > 0 else math.inf)
    return math.log(rho / gap)


def follower_velocity(
    law: FormationLaw, t: float, p_leader: Sequence[float], p_follower: Sequence[float]
) -> np.ndarray:
    """The follower's control ``u_j = (K/2) (eps / rho) e_ij`` of Eq. (13).

    This is the law at one instant; the closed loop is high-gain (``(K/2) eps / rho``
    reaches 1e3/s when ``rho -> rho_inf = 1e-4``): a robot runs its sampled-data form
    :func:`mascot.control.sampled.follower_command` (the tests' continuous-time reference,
    ``tests/reference_integrate.py``, integrates it exactly over a period), never forward
    Euler.

    Parameters
    ----------
    law
        The formation.
    t
        Time (s).
    p_leader, p_follower
        Positions ``p_i`` and ``p_j`` at ``t``.

    Returns
    -------
    numpy.ndarray
        Shape ``(2,)``.

    Raises
    ------
    BarrierViolationError
        If ``mu_hat >= 1``.
    """
    ex, ey = _err(p_leader, p_follower, law.offset)
    g = law.gain_at(t, ex * ex + ey * ey)
    return np.array([g * ex, g * ey])
