"""Energy bookkeeping helpers of the kernels: per-particle energy shares, inverse masses,
the gravitational energy of the periodic images."""

from __future__ import annotations

from numba import njit

from runout.dem._layout import (
    PE_AC,
    PE_AF,
    PE_AL,
    PE_AM,
    PE_AX,
    PE_BC,
    PE_BF,
    PE_BL,
    PE_BM,
    PE_BX,
    PE_EWN,
    PE_EWT,
    PE_KR,
    PE_KT,
    PE_PG,
)


@njit(cache=True, error_model="numpy")
def _store_shares(
    row,
    mi,
    ii,
    mg,
    xi,
    imi,
    vx0,
    vy0,
    vz0,
    vx1,
    vy1,
    vz1,
    wx0,
    wy0,
    wz0,
    wx1,
    wy1,
    wz1,
    cfx,
    cfy,
    cfz,
    ctx,
    cty,
    ctz,
    dfx,
    dfy,
    dfz,
    lfx,
    lfy,
    lfz,
    ltx,
    lty,
    ltz,
    fe,
    ewn,
    ewt,
    fpar,
    ipar,
):
    """One particle's shares of the energy sums of :func:`_update_rows` (the same terms).

    ``row``: its ``pe`` row; ``xi``, ``imi``: its position (before the drift) and periodic
    image; the velocities before (0) and after (1) the kick; the contact, drag and local
    damping forces and torques; ``fe`` its external force.
    """
    dt = fpar[0]
    hdt = 0.5 * dt
    am = fpar[4]
    gx, gy, gz = fpar[1], fpar[2], fpar[3]
    row[PE_KT] = 0.5 * mi * (vx0 * vx1 + vy0 * vy1 + vz0 * vz1)
    row[PE_KR] = 0.5 * ii * (wx0 * wx1 + wy0 * wy1 + wz0 * wz1)
    pg = -mg * (gx * xi[0] + gy * xi[1] + gz * xi[2])
    for a in range(3):
        if ipar[a] != 0:
            pg -= mg * fpar[1 + a] * imi[a] * fpar[10 + a]
    row[PE_PG] = pg
    row[PE_EWN] = ewn
    row[PE_EWT] = ewt
    row[PE_BC] = hdt * (cfx * vx0 + cfy * vy0 + cfz * vz0 + ctx * wx0 + cty * wy0 + ctz * wz0)
    row[PE_AC] = hdt * (cfx * vx1 + cfy * vy1 + cfz * vz1 + ctx * wx1 + cty * wy1 + ctz * wz1)
    fmx = -am * mi * 0.5 * (vx0 + vx1)
    fmy = -am * mi * 0.5 * (vy0 + vy1)
    fmz = -am * mi * 0.5 * (vz0 + vz1)
    tmx = -am * ii * 0.5 * (wx0 + wx1)
    tmy = -am * ii * 0.5 * (wy0 + wy1)
    tmz = -am * ii * 0.5 * (wz0 + wz1)
    row[PE_BM] = hdt * (fmx * vx0 + fmy * vy0 + fmz * vz0 + tmx * wx0 + tmy * wy0 + tmz * wz0)
    row[PE_AM] = hdt * (fmx * vx1 + fmy * vy1 + fmz * vz1 + tmx * wx1 + tmy * wy1 + tmz * wz1)
    row[PE_BL] = hdt * (lfx * vx0 + lfy * vy0 + lfz * vz0 + ltx * wx0 + lty * wy0 + ltz * wz0)
    row[PE_AL] = hdt * (lfx * vx1 + lfy * vy1 + lfz * vz1 + ltx * wx1 + lty * wy1 + ltz * wz1)
    row[PE_BF] = hdt * (dfx * vx0 + dfy * vy0 + dfz * vz0)
    row[PE_AF] = hdt * (dfx * vx1 + dfy * vy1 + dfz * vz1)
    row[PE_BX] = hdt * (fe[0] * vx0 + fe[1] * vy0 + fe[2] * vz0)
    row[PE_AX] = hdt * (fe[0] * vx1 + fe[1] * vy1 + fe[2] * vz1)


@njit(cache=True, error_model="numpy")
def _inverse_masses(mass, inertia, rad, fixed, im, ia):
    """``1/m`` and ``1/(I + m R²)`` of every particle, 0 for fixed ones."""
    for i in range(mass.shape[0]):
        if fixed[i]:
            im[i] = 0.0
            ia[i] = 0.0
        else:
            im[i] = 1.0 / mass[i]
            ia[i] = 1.0 / (inertia[i] + mass[i] * rad[i] * rad[i])


@njit(cache=True, error_model="numpy")
def _image_energy(mass, vol, fixed, image, fpar, ipar):
    """Gravitational energy ``−Σ (m − ρ_f V) g·(k L)`` of the periodic images ``k``."""
    e = 0.0
    if ipar[0] == 0 and ipar[1] == 0 and ipar[2] == 0:
        return e
    rho_f = fpar[13] if ipar[4] != 0 else 0.0
    for i in range(mass.shape[0]):
        if fixed[i]:
            continue
        mg = mass[i] - rho_f * vol[i]
        e -= mg * (
            fpar[1] * image[i, 0] * fpar[10]
            + fpar[2] * image[i, 1] * fpar[11]
            + fpar[3] * image[i, 2] * fpar[12]
        )
    return e
