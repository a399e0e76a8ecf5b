"""Buffer layouts and status codes shared by the DEM kernels and :class:`Simulation`.

The columns of ``ebuf`` (``E_*``: the energy ledger carried between calls of
:func:`runout.dem.engine.advance`), of the per-chunk sums of the pair kernel (``NRP``) and
of the particle kernel (``R_*``), of the per-particle energy shares ``pe`` (``PE_*``), the
chunk sizes and the status codes of a run.
"""

from __future__ import annotations

# ebuf layout
E_KT, E_KR, E_PG, E_EN, E_ET = 0, 1, 2, 3, 4
E_DDASH, E_DFRIC, E_DMASS, E_DLOCAL, E_WFLUID = 5, 6, 7, 8, 9
E_TIME, E_POS, E_OVER, E_DEST = 10, 11, 12, 13
# second halves of the trapezoidal works (contact, mass damping, local damping, fluid) of
# the last step, carried to the next one
E_AC, E_AM, E_AL, E_AF = 14, 15, 16, 17
# the dashpot and friction estimates of the last step (they split the dissipation of the
# next step when that one has no dissipative contact left: a contact that just opened)
E_SD, E_SF = 18, 19
# external forces: the carried second half of their work, and their cumulative work
E_AX, E_WEXT = 20, 21
# open system: energy brought in by added and carried out by removed particles (booked by
# the caller), and the dashpot and friction fractions the last step's dissipation was split
# by (0, 0: none booked)
E_ADDED, E_REMOVED, E_UD, E_UF = 22, 23, 24, 25
# work the change of the time step does (booked by the caller)
E_WDT = 26
E_FIELDS = 28
CHUNK = 256  # particles per parallel task (amortises the call of the row kernel)
NBUF = 6  # force buffer columns: force, torque
SCHUNK = 256  # particles per fused pair-and-update chunk of the serial path
# per-chunk sums of the pair kernel: elastic normal, tangential energy, dashpot and
# friction work, overlaps above the limit (summed), then the per-contact checks of the
# chunk (the first offending contact of each check, not summed): P_NSTEP contacts past
# their critical step, the first one's rows P_SI, P_SJ and its (dt/dt_c)² P_SQ; P_NEN
# contacts that opened having created energy, the first one's rows P_EI, P_EJ, its work
# P_EW, reference energy P_EREF and life in steps P_ESTEPS; P_WORST the largest W/E_ref of
# the contacts that opened, P_QMAX the largest (dt/dt_c)² of the active contacts
P_NSTEP, P_SI, P_SJ, P_SQ = 5, 6, 7, 8
P_NEN, P_EI, P_EJ, P_EW, P_EREF, P_ESTEPS = 9, 10, 11, 12, 13, 14
P_WORST, P_QMAX = 15, 16
NRP = 17
# columns of the per-pair state ``pst``: overlap and signed normal force at the last step
PS_DELTA, PS_FN = 0, 1
NPS = 2
# columns of the per-pair energy audit ``pau`` (read and written for contacts only, kept
# apart from ``pst`` so that the open pairs of the list touch no more memory): work done
# on the particles W, reference energy E_ref, number of steps in contact
PA_W, PA_EREF, PA_STEPS = 0, 1, 2
NPA = 3
# columns of the per-wall-slot audit ``wha``: overlap, normal force, then the PA_* columns
# shifted by two (W, E_ref, steps)
NWA = 5
# per-chunk sums of the particle kernel
R_KT, R_KR, R_PG, R_KPOS = 0, 1, 2, 3
R_EN, R_ET, R_DD, R_DF = 4, 5, 6, 7  # wall contacts
R_BC, R_BM, R_BL, R_BF = 8, 9, 10, 11  # first halves of the works (this step's forces)
R_AC, R_AM, R_AL, R_AF = 12, 13, 14, 15  # second halves (carried to the next step)
R_PGNEXT, R_FAR, R_BAD = 16, 17, 18
R_BX, R_AX = 19, 20  # the two halves of the external forces' work
NRS = 21  # the columns summed over the chunks; the wall-contact checks follow (first
# offender of the chunk, as the P_* columns; R_SW, R_EWALL the wall's index)
R_NSTEP, R_SI, R_SW, R_SQ = 21, 22, 23, 24
R_NEN, R_EI, R_EWALL, R_EW, R_EREF, R_ESTEPS = 25, 26, 27, 28, 29, 30
R_WORST, R_QMAX = 31, 32
NRU = 33
# fpar slots of the per-contact checks: the energy limit (in), the largest W/E_ref of an
# opened contact and (dt/dt_c)² of an active one so far (in/out), the details of a stop
F_ELIM, F_WORST, F_QMAX = 21, 22, 23
F_DW, F_DEREF, F_DSTEPS, F_DQ, F_DWALL = 24, 25, 26, 27, 28
NFPAR = 32

# per-particle shares of the energy sums at the last step of a call (``pe`` columns): the
# shadow kinetic energies, the gravitational energy (periodic images included), the elastic
# energy of the wall contacts, and the first (B) and second (A) halves of the works of the
# contact, mass-damping, local-damping, fluid and external forces
PE_KT, PE_KR, PE_PG, PE_EWN, PE_EWT = 0, 1, 2, 3, 4
PE_BC, PE_BM, PE_BL, PE_BF, PE_BX = 5, 6, 7, 8, 9
PE_AC, PE_AM, PE_AL, PE_AF, PE_AX = 10, 11, 12, 13, 14
NPE = 15

# status codes
OK, NONFINITE, OVERLAP, ENERGY = 0, 1, 2, 3
RENUMBER = 4  # not an error: the caller renumbers the particles and calls again
CONTACT_STEP, CONTACT_ENERGY = 5, 6  # a contact past its critical step, or that created energy
