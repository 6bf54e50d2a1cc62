"""Rail–wheel creep: linear Kalker coefficients and creep-force saturation.

Parameter names follow the 002 paper (which differs from Kalker's numbering):
f11 lateral [N], f12 lateral/spin [N·m], f22 spin [N·m²], f33 longitudinal [N].
For one wheel with longitudinal creepage ξx, lateral creepage ξy and spin
φ [1/m] the linear creep forces and spin moment are

    Tx = −f33·ξx,   Ty = −f11·ξy − f12·φ,   Mz = f12·ξy − f22·φ.

Saturation (optional) scales (Tx, Ty) by the Johnson–Vermeulen law: with
β = |T_linear| / (μ·N),  |T| = μN·(β − β²/3 + β³/27) for β < 3, else μN.
"""
from __future__ import annotations

import math

# Kalker's coefficients for ν = 0.25, a/b = 1 (Kalker's table; reference-data.md)
KALKER_C11 = 4.12  # longitudinal
KALKER_C22 = 3.67  # lateral
KALKER_C23 = 1.47  # lateral/spin


def linear_forces(f11, f12, f22, f33, xi_x, xi_y, phi):
    """(Tx [N], Ty [N], Mz [N·m]) of one wheel from its creepages (linear Kalker)."""
    return -f33 * xi_x, -f11 * xi_y - f12 * phi, f12 * xi_y - f22 * phi


def johnson_vermeulen(tx: float, ty: float, mu: float, normal: float) -> tuple[float, float]:
    """Saturated (Tx, Ty) [N] for friction coefficient ``mu`` and normal load ``normal`` [N]."""
    t = math.hypot(tx, ty)
    limit = mu * max(normal, 0.0)
    if t == 0.0 or limit == 0.0:
        return (0.0, 0.0) if limit == 0.0 else (tx, ty)
    beta = t / limit
    sat = limit * (beta - beta * beta / 3.0 + beta ** 3 / 27.0) if beta < 3.0 else limit
    return tx * sat / t, ty * sat / t


def kalker_coefficients(G: float, ab: float, c11: float = KALKER_C11, c22: float = KALKER_C22,
                        c23: float = KALKER_C23, c33: float = 1.1):
    """(f11, f12, f22, f33) in the 002 paper's naming, from the shear modulus G [Pa]
    and the contact ellipse's product of semi-axes ab [m²] (Kalker: lateral G·ab·C22,
    lateral/spin G·(ab)^1.5·C23, spin G·(ab)²·C33, longitudinal G·ab·C11)."""
    return G * ab * c22, G * ab ** 1.5 * c23, G * ab * ab * c33, G * ab * c11
