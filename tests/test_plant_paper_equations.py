"""The paper's equations against the reference dynamics: the compact ones hold, and each printed
expanded term found wrong is pinned here (printed form fails, the corrected form holds).
See docs/model.md, "Errata"."""

from __future__ import annotations

import numpy as np
from plant_helpers import random_inertia, random_state, reference_motion

N = 100


def _cases(seed: int, eps_range: float = np.pi):
    rng = np.random.default_rng(seed)
    for _ in range(N):
        A, B = random_inertia(rng), random_inertia(rng)
        s = random_state(rng)
        s["eps"] = rng.uniform(-eps_range, eps_range)
        yield A, B, s, reference_motion(A, B, s)


def _j_eq(A, eps):  # (A.6) without B_k
    return A[0, 0] * np.sin(eps) ** 2 + A[2, 2] * np.cos(eps) ** 2 - A[0, 2] * np.sin(2 * eps)


def _rel(a: float, b: float) -> float:
    return abs(a - b) / (abs(a) + abs(b) + 1e-3)


def test_eq14_B4_elevation_equation_holds() -> None:
    for A, _B, s, r in _cases(1):
        (ar, ae, ad), (dar, dae, dad) = r["wa"], r["dwa"]
        rhs = (
            s["T_el"]
            + (A[2, 2] - A[0, 0]) * ar * ad
            + A[0, 2] * (ar**2 - ad**2)
            - A[1, 2] * (dad - ae * ar)
            - A[0, 1] * (dar + ae * ad)
        )
        assert _rel(A[1, 1] * dae, rhs) < 1e-12


def _td_printed(A, B, s, r, a9_coefficient: str) -> float:
    """T_d1 + T_d2 + T_d3, eqs (A.7)-(A.9) as printed (a9_coefficient='re') or corrected ('rd')."""
    eps, epd, edd = s["eps"], s["eps_d"], r["eps_dd"]
    sn, cs, s2, c2 = np.sin(eps), np.cos(eps), np.sin(2 * eps), np.cos(2 * eps)
    bn, be, bk = r["wb"]
    dbn, dbe, _ = r["dwb"]
    ae_ = r["wa"][1]
    Ar, Ae, Ad, Are, Ard, Ade = A[0, 0], A[1, 1], A[2, 2], A[0, 1], A[0, 2], A[1, 2]
    Bn, Be, Bne, Bnk, Bke = B[0, 0], B[1, 1], B[0, 1], B[0, 2], B[1, 2]
    td1 = (Bn + Ar * cs**2 + Ad * sn**2 + Ard * s2 - (Be + Ae)) * bn * be
    td2 = (
        -(Bke + Ade * cs - Are * sn) * (dbe + bn * bk)
        - (Bne + Are * cs + Ade * sn) * (bn**2 - be**2)
        - (Bnk + (Ad - Ar) * sn * cs + Ard * c2) * (dbn - be * bk)
    )
    p = Are if a9_coefficient == "re" else Ard
    td3 = (
        epd * ((Ar - Ad) * (bn * c2 - bk * s2))
        + epd * (2 * p * (bn * s2 + bk * c2))
        + edd * (Are * sn - Ade * cs)
        + epd * ((Ade * sn + Are * cs) * (ae_ + be) - Ae * bn)
    )
    return td1 + td2 + td3


def test_A5_A6_azimuth_equation_with_A9_corrected() -> None:
    worst_printed = 0.0
    for A, B, s, r in _cases(2):
        j_eq = B[2, 2] + _j_eq(A, s["eps"])
        td_ref = j_eq * r["dwb"][2] - s["T_az"]  # (A.5): J_eq dw_Bk = T_AZ + T_d
        assert _rel(_td_printed(A, B, s, r, "rd"), td_ref) < 1e-11
        worst_printed = max(worst_printed, _rel(_td_printed(A, B, s, r, "re"), td_ref))
    # erratum: (A.9)'s second term carries A_re where A_rd belongs
    assert worst_printed > 1e-2


def test_A10_LOS_azimuth_rate_form_holds() -> None:
    for A, B, s, r in _cases(3):
        eps = s["eps"]
        j_eq = B[2, 2] + _j_eq(A, eps)
        td = j_eq * r["dwb"][2] - s["T_az"]
        ar, ae, _ = r["wa"]
        td_prime = j_eq * (r["dwb"][0] * np.sin(eps) + ar * (ae - r["wb"][1]))
        rhs = s["T_az"] * np.cos(eps) + td * np.cos(eps) + td_prime
        assert _rel(j_eq * r["dwa"][2], rhs) < 1e-11


def test_A12_has_omega_pi_for_omega_pk() -> None:
    """(A.12) rewrites (A.8) with (4); its second factor prints w_Bn w_pi where (4b) gives w_Bn w_pk."""
    worst = {"printed": 0.0, "fixed": 0.0}
    for A, B, s, r in _cases(4):
        eps, eta = s["eps"], s["eta"]
        sn, cs = np.sin(eps), np.cos(eps)
        bn, be, _ = r["wb"]
        dpi, dpj, _ = s["w_p_dot"]
        pi_, _, pk = s["w_p"]
        Ar, Ad, Are, Ard, Ade = A[0, 0], A[2, 2], A[0, 1], A[0, 2], A[1, 2]
        Bne, Bnk, Bke = B[0, 1], B[0, 2], B[1, 2]
        bnd, bed, bk = r["dwb"][0], r["dwb"][1], r["wb"][2]
        td2 = (
            -(Bke + Ade * cs - Are * sn) * (bed + bn * bk)
            - (Bne + Are * cs + Ade * sn) * (bn**2 - be**2)
            - (Bnk + (Ad - Ar) * sn * cs + Ard * np.cos(2 * eps)) * (bnd - be * bk)
        )
        for key, w in (("printed", pi_), ("fixed", pk)):
            a12 = (
                (Bnk + (Ad - Ar) * sn * cs + Ard * (2 * cs**2 - 1))
                * (-dpj * np.sin(eta) - dpi * np.cos(eta) + be * pk)
                - (Bke + Ade * cs - Are * sn) * (dpj * np.cos(eta) - dpi * np.sin(eta) + bn * w)
                - (Bne + Are * cs + Ade * sn) * (bn**2 - be**2)
            )
            worst[key] = max(worst[key], _rel(a12, td2))
    assert worst["fixed"] < 1e-11
    assert worst["printed"] > 1e-2


def _td_el_expanded(A, s, r, fixed: bool) -> float:
    """(B.6) = sum of (B.7)-(B.16). ``fixed=False``: as printed (w_Bc read as w_Be, B.15 read as
    printed); ``fixed=True``: B.7 signs corrected, B.15's missing w_Bn^2 restored and the A_rd group
    (B.10-B.12, B.14, B.15) replaced by A_rd (w_Ar^2 - w_Ad^2) with (A.14)."""
    eps, eta = s["eps"], s["eta"]
    sn, cs, tg = np.sin(eps), np.cos(eps), np.tan(eps)
    bn, be, _ = r["wb"]
    ad = r["wa"][2]
    pk = s["w_p"][2]
    dpi, dpj, dpk = s["w_p_dot"]
    Ar, Ad, Are, Ard, Ade = A[0, 0], A[2, 2], A[0, 1], A[0, 2], A[1, 2]
    dA = Ad - Ar
    sg = 1.0 if fixed else -1.0
    t = {}
    t[7] = (Ade * sn + Are * cs) * (
        (-2 * be * ad + sg * 2 * be * bn * sn) / cs + be * pk - dpi * np.cos(eta) - sg * dpj * np.sin(eta)
    )
    t[8] = be * bn * (Ade * cs - Are * sn)
    t[9] = dA * (2 * cs - 1 / cs) * (bn * ad - bn**2 * sn)
    t[16] = dA * tg * (2 * ad * bn * sn - ad**2 - bn**2 * sn**2)
    t[13] = (dpk + r["eta_dd"]) * (Are * sn - Ade * cs)
    if fixed:
        t[15] = dA * sn * cs * bn**2
        t[10] = Ard * (bn**2 / cs**2 - 2 * bn * ad * sn / cs**2 + ad**2 * (tg**2 - 1))
    else:
        t[10] = -4 * Ard * bn * ad * sn
        t[11] = 2 * Ard * bn * ad * tg**2
        t[12] = Ard * ad**2 * (1 / cs**2 - 2)
        t[14] = Ard * bn**2 * (-2 * sn**2 + tg**2)
        t[15] = dA * sn * cs + 2 * Ard * bn**2
    return sum(t.values())


def test_B6_B16_expanded_elevation_disturbance_errata() -> None:
    worst = {True: 0.0, False: 0.0}
    for A, _B, s, r in _cases(5, eps_range=1.3):
        td_ref = A[1, 1] * r["dwa"][1] - s["T_el"]  # (B.4)/(B.5)
        for fixed in (True, False):
            worst[fixed] = max(worst[fixed], _rel(_td_el_expanded(A, s, r, fixed), td_ref))
    assert worst[True] < 1e-10
    assert worst[False] > 1e-2


def test_B_errata_isolated() -> None:
    """Each erratum alone: with only the named inertia term non-zero, the printed form fails."""
    rng = np.random.default_rng(6)
    for which in ("diag", "Are", "Ade", "Ard"):
        bad = 0.0
        for _ in range(50):
            A = np.diag(rng.uniform(1, 2, 3)) * 0.01
            idx = {"Are": (0, 1), "Ade": (1, 2), "Ard": (0, 2)}.get(which)
            if idx:
                A[idx] = A[idx[::-1]] = rng.uniform(-3e-3, 3e-3)
            B = np.diag(rng.uniform(1, 2, 3)) * 0.01
            s = random_state(rng)
            s["eps"] = rng.uniform(-1.3, 1.3)
            r = reference_motion(A, B, s)
            td_ref = A[1, 1] * r["dwa"][1] - s["T_el"]
            assert _rel(_td_el_expanded(A, s, r, True), td_ref) < 1e-10
            bad = max(bad, _rel(_td_el_expanded(A, s, r, False), td_ref))
        # diag: B.15 missing w_Bn^2; Are/Ade: B.7 signs; Ard: the A_rd group
        assert bad > 1e-3, which


def _td3(A, s, r) -> float:
    """T_d3 of (A.9) with the A_rd correction."""
    eps, epd, edd = s["eps"], s["eps_d"], r["eps_dd"]
    sn, cs, s2, c2 = np.sin(eps), np.cos(eps), np.sin(2 * eps), np.cos(2 * eps)
    bn, be, bk = r["wb"]
    ae = r["wa"][1]
    Ar, Ae, Ad, Are, Ard, Ade = A[0, 0], A[1, 1], A[2, 2], A[0, 1], A[0, 2], A[1, 2]
    return (
        epd * ((Ar - Ad) * (bn * c2 - bk * s2))
        + epd * (2 * Ard * (bn * s2 + bk * c2))
        + edd * (Are * sn - Ade * cs)
        + epd * ((Ade * sn + Are * cs) * (ae + be) - Ae * bn)
    )


def _a13(A, s, r) -> float:
    """(A.13) as printed."""
    eps, eta = s["eps"], s["eta"]
    sn, cs, tg = np.sin(eps), np.cos(eps), np.tan(eps)
    bn, be, _ = r["wb"]
    _, ae, ad = r["wa"]
    dae = r["dwa"][1]
    dpi, dpj, _ = s["w_p_dot"]
    Ar, Ae, Ad, Are, Ade = A[0, 0], A[1, 1], A[2, 2], A[0, 1], A[1, 2]
    return (
        dae * (Are * sn - Ade * cs)
        + ad * bn * (Ade - Are * tg)
        + (Ade * cs - Are * sn) * (dpj * np.cos(eta) - dpi * np.sin(eta))
        + bn**2 * (Are * tg - Ade) * sn
        + 2 * ad * be * (Ar - Ad) * sn
        + 2 * Are * ad * (ae - be) * (2 * cs - 1 / cs)
        + (ae - be) * ((Ade * sn + Are * cs) * (ae + be) - Ae * bn)
        + 2 * Are * (ae - be) * bn * tg
        + ae * bn * (Ar - Ad)
    )


def test_A13_does_not_reproduce_Td3_and_A15_holds() -> None:
    """(A.13) matches neither T_d3 nor T_d3 cos(eps) (not used); (A.15) equals T'_d of (A.10)."""
    worst13, worst13c = 0.0, 0.0
    for A, B, s, r in _cases(9, eps_range=1.3):
        eps, eta = s["eps"], s["eta"]
        sn, cs, tg = np.sin(eps), np.cos(eps), np.tan(eps)
        td3 = _td3(A, s, r)
        worst13 = max(worst13, _rel(_a13(A, s, r), td3))
        worst13c = max(worst13c, _rel(_a13(A, s, r), td3 * cs))
        j_eq = B[2, 2] + _j_eq(A, eps)
        bn, be, _ = r["wb"]
        ar, ae, ad = r["wa"]
        dpi, dpj, _ = s["w_p_dot"]
        pk = s["w_p"][2]
        td_prime = j_eq * (r["dwb"][0] * sn + ar * (ae - be))
        a15 = j_eq * (
            -be * bn * (1 + sn**2) / cs
            - ad * ae * tg
            + 2 * ad * be * tg
            + (dpi * np.cos(eta) + dpj * np.sin(eta)) * sn
            - be * pk * sn
            + ae * bn / cs
        )
        assert _rel(a15, td_prime) < 1e-10
    assert worst13 > 1e-1 and worst13c > 1e-1
