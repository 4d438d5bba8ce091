"""Verification studies of the cutting environment (prints tables; not a test).

    python bench/dem_cutting_study.py scratch     [--specimen NAME] [--material NAME|FILE.json]
                                                  [--depths-mm ...] [--run-seeds ...]
                                                  [--speed-m-s ...] [--safety ...]
                                                  [--damping A] [--friction MU]
                                                  [--clean-level 0..3] [--zone-mm Z]
                                                  [--length-mm L] [--layer-mm H] [--csv OUT]
                                                  [--profile-mm BIN]
                                                  [--fracture-energy-factor F]
                                                  [--bond-strength-factors FT FC]
    python bench/dem_cutting_study.py speed       [--specimen NAME] --depths-mm D
                                                  --speed-m-s V1 V2 ...
    python bench/dem_cutting_study.py transition  --fine-factors K ... [--depths-mm ...] [--seeds ...]
                                                  [--specimen-size-mm W H F] [--run-seeds ...]
                                                  [--softening-ratio KF] [--csv OUT]
    python bench/dem_cutting_study.py regimes     --csv-in A.csv [B.csv ...] [--ucs-mpa U]
    python bench/dem_cutting_study.py convergence [--depths-mm D] [--fine-factors K KF]
    python bench/dem_cutting_study.py finesize    [--fine-factor K]
    python bench/dem_cutting_study.py brittleness [--ucs-fine --fine-factor K --seeds ...]
                                                  [--bond-strength-factors FT FC]
    python bench/dem_cutting_study.py tool        [--wob-kn 3] [--mass-kg 0.05] [--run-seeds ...]
                                                  [--layer-mm H] [--length-mm L] [--lattice-nx 120]
        (the measured case: tool --wob-kn 10 --mass-kg 0.05 --layer-mm 8 --length-mm 12
         --block-mm 16 --run-seeds 0 1 2; the defaults of layer and length, 5 and 6 mm,
         are the scratch study's)

Environment variables: ``NUMBA_NUM_THREADS=1`` is set here (shared machines).

``scratch``: fixed-depth cuts with a sharp cutter (``second="up"``), Fs against
depth: slope, R^2 of the line through the depths, intrinsic specific energy
``eps = Fs / (w d)`` against the material's UCS (Richard et al. 2012, "The scratch
test as a means to measure strength of sedimentary rocks", Rock Mech Rock Eng
45:3, doi:10.1007/s00603-012-0251-1: in the ductile regime eps ~ UCS), Fn/Fs.
Default specimen: the shipped graded one (``ledgerwood_graded_seed0``: top 4 mm
three times finer than the calibrated Ledgerwood body), cut over a block of
``--block-mm`` (the cut length plus margin) so the particles beyond the cutter's
travel cost nothing.

``speed``: eps at one depth against the cutter speed (the quasi-static speed is
the one below which eps stops changing).

``transition``: for each ``--fine-factors`` value, the UCS of all-fine specimens
(genesis seeds ``--seeds``), a graded specimen re-made at that fine factor
(``--specimen-size-mm``, ``--specimen-seed``, ``--porosity-tolerance``), the depth
series over ``--run-seeds``, and the two-regime fit of `dem.cutting.scratch_regimes`
(the ductile plateau eps d meets the brittle branch beta sqrt(d) at d*) and the
change point of `dem.cutting.scratch_plateau_end` (the last depth on the plateau
and the first beyond it: the force may fall there as chips form); then both
against the mean fine diameter. ``regimes --csv-in A.csv ...`` refits cuts that
``scratch --csv`` or ``transition --csv`` wrote (no DEM run; ``--ucs-mpa`` for the
ratio). ``--softening-ratio KF`` gives every bond the softening ratio KF in place of
the material's one fracture energy (`dem.params`: a bond's G then grows with its
length, as in PFC's brittle bonds).

``convergence``: default resolution (shipped graded, safety 0.8, speed V)
against a finer particle size, half the speed and half the time step; changes
of Fs and MSE in %.

``finesize``: UCS test (`dem.calibration.ucs_test`, 1/s, as the calibration) on
the coarse seed-0 specimen and on an all-fine specimen of the same shape scaled
down by the fine factor (same number of particles across), plus one of the
coarse specimen's size at the fine radii when ``--full`` is given.

``brittleness --ucs-fine``: UCS and Brazilian strength on all-fine specimens
(fine factor ``--fine-factor``, genesis seeds ``--seeds``), for a material
modified by ``--bond-strength-factors`` and the like.

``brittleness``: Brazilian tensile strength of the calibrated material and the
length ``l = (K_Ic/UCS)^2`` below which a cut is ductile (Huang & Detournay
2008, "Intrinsic length scales in tool-rock interaction", Int J Geomech 8:1),
with the bonded-particle estimate ``K_Ic ~ sigma_t sqrt(pi R)``.

``tool``: force-controlled cuts (rigid and pVARD) and the mean vertical rock
force against W over the steady window (`dem.cutting.outputs.force_balance`),
with an effective drill-string mass (``--mass-kg``, per metre of the 2D cut).

Measured with the negative-rake cutter (cache version 4; 2026-12-13, 1 Numba
thread, shared 2-core machine at load 2-3):

- ``scratch --depths-mm 0.05 0.1 0.15 0.2 0.3 0.6 --run-seeds 0 1 2`` (default
  material, 9 mm x 5 mm block, 6 mm cuts): eps/UCS 0.51 +- 0.18, 0.29 +- 0.06,
  0.32 +- 0.07, 0.13 +- 0.02, 0.11 +- 0.03, 0.10 +- 0.07; Fs 1.37, 1.56, 2.58,
  1.45, 1.81, 3.27 kN/m; Fn/Fs 0.20-1.15 (0.65 on average; the positive-rake
  cutter of before gave 0.12 at 0.6 mm, tan(psi - theta) = 0.115); line through
  the depths per seed R^2 0.13, 0.20, 0.84. Still brittle: the cutter is in
  contact 8-54 % of the time, chips run ahead of it. On the whole graded specimen
  (``--layer-mm 10 --block-mm 25 --length-mm 12``, seed 0) eps/UCS is 0.09 at
  0.3 mm and 0.07 at 0.6 mm. Without cleaning (seed 0, 0.6 mm) the cutter stays
  in contact and Fs roughly doubles (eps ~ 0.2 UCS): level-1 cleaning deletes
  chips that crack off ahead of the cutter before it reaches them.
- ``tool --wob-kn 10 --mass-kg 0.05 --layer-mm 8 --length-mm 12 --block-mm 16
  --run-seeds 0 1 2`` (graded specimen, 684 disks, cutter mass 0.01 kg, pVARD
  K = 2 MN/m, C = 50 N s/m): |mean F_rock / W - 1| over the steady window is
  0.33 %, 0.13 %, 0.03 % (rigid) and 0.12 %, 0.42 %, 0.41 % (pVARD); the
  ledger says the whole difference is the tool's momentum change. (The windows
  are 3.5-7 ms, the last 80 % of the engaged cut: the dominant frequency of the
  cutter's height is its slow drift, so at most one whole period is trimmed.) DOC 0.77-2.37
  mm (rigid) and -0.11-1.24 mm (pVARD): at this W the cutter either cuts or rides
  on the surface, seed by seed. With W = 3 kN/m it rides (seed 0: mean DOC -0.19
  mm, the error 0.00 %). On a thin block (4 mm layer) the cut splits the block
  through and the cutter climbs the tilted half: keep the layer >= 8 mm.

Measured before the cutter fix (the face leaned back, a positive rake), kept
for the record:

Measured (2026-12-13, 1 Numba thread, shared 2-core machine at load 6-9; single
6 mm cuts at 1 m/s, sharp cutter, cleaning level 1 in a 2.5 mm zone, damping 0.7,
cutter friction 0.5, on a 9 mm x 5 mm block of the graded specimen): eps/UCS
0.51 +- 0.06 at d = 0.15 mm (seeds 0-2), 0.14 +- 0.06 at 0.3 mm, 0.02-0.03 at
0.6 mm, 0.02-0.04 at 1.2-2.4 mm (12 mm cuts: 0.45, 0.16, 0.30, 0.16, 0.12, 0.09
at 0.05-0.30 mm, Fs ~ 0.9-2.5 kN/m at every depth): Fs does not grow with d, the cut is
brittle (chips run 3-5 mm ahead of the cutter, the cutter is in contact 20-60 %
of the time) from half a fine particle diameter on. sigma_t = 8.2 MPa (UCS/sigma_t
7.0) gives l ~ 0.03 mean particle diameters at any particle size: the ductile
regime of this bond model lies below the particle scale. See the helper report
of issue 6 for the full tables.

Measured with softening bonds (2026-12-13, same conditions and block, 1 Numba
thread, shared 2-core machine at load 3-4.6, ``--run-seeds 0 1 2``, 6 mm cuts;
eps/UCS, mean Fs [kN/m] and Fn/Fs at d = 0.05, 0.1, 0.15, 0.2, 0.3, 0.6 mm):

- brittle ``calibrated_ledgerwood`` (UCS 54.3 MPa): eps/UCS 0.48, 0.30, 0.51,
  0.40, 0.14, 0.04; Fs 1.3, 1.6, 4.2, 4.4, 2.3, 1.4; Fn/Fs 0.68, 0.72, 0.41,
  0.40, 0.77, 0.16; line through d <= 0.3 mm (15 runs): slope 0.10 UCS, R^2 0.11.
- ``calibrated_ledgerwood_soft`` (G 36 J/m^2, calibrated at R_min 0.35 mm: UCS
  54.3 MPa there, 73 +- 10 MPa at the cutting zone's R_min 0.117 mm, ``finesize``):
  eps/UCS(54.3) 1.79, 0.89, 0.56, 0.14, 0.16, 0.13; Fs 4.9, 4.8, 4.6, 1.6, 2.6,
  4.2 (flat, then a drop); Fn/Fs 0.20, 0.54, 0.45, 0.28, 0.20, 0.36; d <= 0.3 mm:
  slope -0.22 UCS, R^2 0.47.
- ``calibrated_ledgerwood_soft_fine`` (G 31.8 J/m^2, calibrated at R_min 0.117 mm:
  UCS 57.2 MPa): eps/UCS 0.60, 0.36, 0.40, 0.21, 0.37, 0.07; Fs 1.7, 2.1, 3.4,
  2.4, 6.3, 2.5; Fn/Fs 0.42, 0.47, 0.37, 0.34, 0.39, 0.62; d <= 0.3 mm: slope
  0.30 UCS, R^2 0.58 (0.79 on the seed means).

Softening does not give the ductile regime at this resolution: eps stays below
0.7 UCS except at sub-particle depths (0.05-0.1 mm, where it is a constant-force
scraping of the surface particles, eps ~ 1/d), and Fs(d) is not linear. A
single-edge-notched tension estimate (``bench/dem_toughness_study.py``, fine
specimen, seed 0) gives K_I ~ 0.81 MPa m^0.5 for both the brittle and the
fine-calibrated soft material (the calibration lowers sigma_c to 25.5 MPa,
which takes back what G adds), so (K/UCS)^2 ~ 0.2 mm, 0.6 mean fine diameters:
the ductile length is still below the particle scale. (The same estimate on
the coarse specimen gives the brittle material 1.49 MPa m^0.5, ~sqrt(3) times
the fine value, K ~ sqrt(R) as for a brittle lattice, and the fine-calibrated
soft one 0.96: G makes the toughness far less size-dependent. These K are
upper estimates, free-end SENT factor on clamped ends, a 2-6 mm notch; they
are ~4x the ``brittleness`` estimate sigma_t sqrt(pi R).) A 12 mm cut with the
fine-calibrated soft material, seed 0: eps/UCS 0.93, 0.16, 0.11, 0.10, 0.13
at 0.05, 0.1, 0.15, 0.2, 0.3 mm (R^2 0.00). Sensitivity, four times the
fracture energy (G 127 J/m^2, K-equivalent 2.4 MPa m^0.5, the fine-calibrated
micro-parameters otherwise, not re-calibrated: UCS 71.2 MPa at R_min 0.117 mm,
seed 0; ``--material FILE.json``), seeds 0-2: Fs 4.0, 6.4, 4.2, 1.8, 7.8 kN/m,
eps/UCS(71.2) 1.13, 0.90, 0.40, 0.13, 0.36, Fn/Fs 0.29, 0.31, 0.46, 0.50,
0.17 at 0.05-0.3 mm; R^2 0.11. Every material shows the same dip at 0.2 mm: the
run seeds jitter velocities on one packing, so at these depths Fs follows the
surface particles of that packing more than the bond law. The
transition-depth study (fine factor 2 vs 3) was not run: with no ductile
plateau there is no transition to locate.

Rolling resistance (``--rolling-friction MU``: `dem.ContactParams.rolling_friction`
on the brittle calibrated material; each cleaning builds a new `dem.Simulation`, so
the rolling moments, like the shear forces, restart from 0 after a deletion; the UCS is then measured on an all-fine
specimen, fine factor 3, seed 0: 53.3 MPa at mu_r 0.3, 55.8 at 1.0; 2026-12-13,
shared 2-core machine at load 2-3, seeds 0-2, same block and cuts): eps/UCS at
0.05, 0.1, 0.15, 0.2, 0.3, 0.6 mm is 0.80, 0.57, 0.29, 0.17, 0.17, 0.11
(mu_r 0.3) and 0.58, 0.19, 0.16, 0.20, 0.08, 0.14 (mu_r 1.0); R^2 per seed
0.15, 0.41, 0.07 and 0.57, 0.67, 0.66. Disks that resist rolling do not bring
the ductile regime either. Without cleaning (``--clean-level 0``, mu_r 0.3,
seed 0) the cutter stays in contact and Fs = 7.3, 7.9, 11.4 kN/m at 0.1, 0.3,
0.6 mm: a line of slope 0.16 UCS on an intercept of 6 kN/m, about UCS x one
particle radius, the bluntness the particle scale gives a "sharp" cutter (the
four-times-G material without cleaning: 12.4, 11.7, 18.1, 29.1 kN/m at 0.15,
0.3, 0.6, 0.9 mm, slope ~0.4 UCS above 0.3 mm).

Finer particles and a tougher material together (2026-12-13, load 1-3): the
four-times-G material on a specimen re-made with fine factor 10 (``--specimen
FILE.npz``, made by genesis from ``--specimen-fine-factor 10 --specimen-size-mm
8 5.5 2.6``: 2292 disks, R_min 0.035 mm, mean fine diameter ~0.1 mm; UCS there
85.5 MPa on an all-fine specimen, seed 0, 379 s, measured by ``--ucs-fine
--fine-factor 10`` in a first run whose genesis then failed, and passed to the
cuts as ``--ucs-mpa 85.5``), ``--layer-mm 2.5 --block-mm 6
--length-mm 4``, 1614 disks, seed 0, 3-6 min a cut: eps/UCS 0.52, 0.30, 0.17,
0.13, 0.17 at 0.05, 0.1, 0.2, 0.3, 0.5 mm, Fs 2.2, 2.6, 2.9, 3.4, 7.3 kN/m,
contact 0.15-0.58, line R^2 0.88 with slope 0.13 UCS. Its ductile length
(K/UCS)^2 ~ 0.8 mm is ~8 mean fine diameters, so d = 0.1-0.5 mm lies inside it
and is 1-5 diameters deep, and still the cut chips. Snapshots of a brittle
0.2 mm cut (shipped specimen, seed 0) show why the cutter is out of contact
most of the time: the rock 1.5-2.5 mm ahead of the face spalls off down to
below the cut line, and cleaning deletes it before the cutter arrives.

Contact history across cleanings. Every figure above was measured with the
behaviour of cache versions up to 4, where each cleaning restarted every contact's
shear force from 0 (now ``--reset-history``; `CuttingRun(keep_history=False)`).
With the history kept (the default since cache version 5), default material,
seeds 0-2, the depths above: eps/UCS 0.44 +- 0.09, 0.36 +- 0.12, 0.32 +- 0.09,
0.14 +- 0.04, 0.12 +- 0.05, 0.06 +- 0.03 against 0.51 +- 0.18, 0.29 +- 0.06,
0.32 +- 0.07, 0.13 +- 0.02, 0.11 +- 0.03, 0.10 +- 0.07 reset (the latter bit for
bit the figures of the negative-rake cutter above); R^2 0.13, 0.13, 0.29. The
artefact does not explain the brittle cut.

Force profile along the cut (``--profile-mm``; 2026-12-13, cache version 5, 1
Numba thread, load 1-2). ``scratch --depths-mm 0.1 0.3 0.6 --profile-mm 0.5``
(default material, seed 0): eps/UCS 0.26, 0.07, 0.03; from the first contact on
the cutter is in contact 0.22, 0.24, 0.29 of its travel, Fs while in contact is
1.20, 0.31, 0.16 UCS x d, its peak 13.6, 7.0, 3.0 UCS x d; 5, 4, 5 force-free
gaps of at least 0.1 mm, the longest 1.65, 2.08, 1.67 mm, together 0.73, 0.73,
0.68 of the travel. The four-times-G material on the fine-factor-10 specimen
(``--material calibrated_ledgerwood_soft_fine --fracture-energy-factor 4
--specimen-fine-factor 10 --specimen-size-mm 8 5.5 2.6 --ucs-mpa 85.5
--depths-mm 0.3``, the whole 8 mm specimen, 6 mm cut, 380 s): eps/UCS 0.11, in
contact 0.20 of the travel, Fs while in contact 0.57 and its peak 3.48 UCS x d.
The cutter loads the first grains far above UCS x d, a crack frees the rock ahead
of it, and it then cuts air.

A ductile scratch (2026-12-13, 2-3 jobs on the 2-core machine, 7-12 min a cut):
the same four-times-G material and fine-factor-10 specimen without cleaning
(``--clean-level 0``), the whole 8 mm specimen (2289 disks in the block), 6 mm
cuts. Fs [kN/m] (eps/UCS with UCS 85.5 MPa; Fn/Fs) at d = 0.1, 0.2, 0.3, 0.4,
0.5 mm, run seed 0: 8.02 (0.94; 0.71), 14.38 (0.84; 0.72), 24.47 (0.95; 0.57),
24.63 (0.72; 0.54), 33.42 (0.78; 0.53); run seed 1: 8.38 (0.98; 0.75), 16.41
(0.96; 0.65), 21.53 (0.84; 0.62), 7.04 (0.21; 0.41), 28.27 (0.66; 0.54); run
seed 2 (0.1-0.3 mm): 7.25 (0.85; 0.78), 15.11 (0.88; 0.59), 17.28 (0.67; 0.57).
The cutter is in contact for 0.99-1.00 of the travel in every cut. Over 0.1-0.3
mm the line through Fs has R^2 0.983, 0.984, 0.903 (seeds 0, 1, 2); on the seed
means its slope is 66 MPa (0.77 UCS), intercept 1.5 kN/m, R^2 0.995; eps is
0.88 +- 0.10 UCS over the nine cuts, one (0.67) below 0.7. Fs rises over the first
~1 mm of travel as crushed rock builds up in front of the face, then fluctuates
about its mean (0.6-1.6 UCS x d per 0.5 mm bin). At 0.4-0.5 mm the cut is no
longer steady. In three of the four cuts the last 1-1.5 mm lose their force
(0.0-0.4 UCS x d) as the rock left between the cutter and the far wall of the
8 mm specimen breaks away (over the first 4.5 mm eps is 0.75-0.87 UCS there); in
the fourth (0.4 mm, seed 1) a crack frees the rock ahead after 2 mm of travel and
the cutter pushes it at 0.1 UCS x d for the remaining 4 mm. Whether that is the
brittle regime (the depth is half the ductile length) or the small specimen (a
5 mm thick block) these cuts cannot tell: that needs a larger fine specimen.
The same cut with level-1 cleaning chips (0.3 mm: eps 0.11 UCS, in contact
0.20): without cleaning the crushed rock stays in front of the face. ``tests/dem/test_cutting_ductile_slow.py``
repeats seed 0 at 0.1-0.3 mm.

The transition depth against particle size (2026-12-14, 2-3 jobs on the 2-core
machine): the same four-times-G material without cleaning, on graded specimens
12 x 5.5 mm with a 2.6 mm fine layer re-made at fine factors 5, 7 and 10 (genesis
seed 0, ``--porosity-tolerance 0.04``: at 12 mm wide these packings reach porosity
0.13-0.14 and genesis's default band refuses them; 861, 1681 and 3426 disks in the
12 mm block), 6 mm cuts, each compared with the UCS of an all-fine specimen of its
own fine factor (seed 0: 79.7, 88.2, 85.5 MPa). Run, per fine factor K, as::

    python bench/dem_cutting_study.py scratch --material calibrated_ledgerwood_soft_fine \
      --fracture-energy-factor 4 --specimen-size-mm 12 5.5 2.6 --block-mm 12 \
      --clean-level 0 --profile-mm 0.5 --porosity-tolerance 0.04 --specimen-fine-factor K \
      --ucs-mpa U --depths-mm ... --run-seeds ... --csv OUT.csv

(fine factor 5 with ``--ucs-fine --fine-factor 5 --seeds 0`` instead of
``--ucs-mpa``; later runs read the specimen back with ``--specimen FILE.npz``), and
the depths beyond 1.3 mm at fine factor 5 on a 12 x 8 mm specimen with a 5 mm fine
layer (``--specimen-size-mm 12 8 5 --layer-mm 8``, 1651 disks). eps/UCS by depth:

- fine factor 5 (mean fine diameter 0.20 mm), run seeds 0, 1, 2: 0.55/0.78/0.55
  (0.1 mm), 0.55/0.43/0.43 (0.2), 0.48/0.45/0.56 (0.3), 0.69/0.54/0.54 (0.45),
  0.70/0.66/0.44 (0.6), 0.61/0.63/0.58 (0.9), 0.47/0.53/0.51 (1.3); the 8 mm
  specimen: 0.77 (0.9 mm, seed 0), 0.47/0.10 (1.3, seeds 1/2), 0.35/0.56/0.58
  (1.8, seeds 0/1/2), 0.11 (2.6, seed 0).
- fine factor 7 (0.14 mm), run seeds 0, 1: 0.56/0.63 (0.1), 0.72/0.56 (0.2),
  0.76/0.54 (0.3), 0.53/0.62 (0.45), 0.64/0.71 (0.6), 0.89/0.90 (0.9), 0.78/0.68
  (1.3), 0.20/0.26 (1.8).
- fine factor 10 (0.10 mm), run seed 0: 0.88 (0.2), 0.98 (0.6), 1.05 (0.9), 0.61
  (1.3), 0.57 (1.8); Fs 15.0, 50.2, 80.9, 68.0, 87.7 kN/m; run seed 1 at 1.3 mm:
  0.82.

The cutter is in contact for 0.90-1.00 of the travel in every cut. A cut that chips
shows one chip in its force profile: Fs ~ UCS x d for 1-4 mm of travel, then a crack
frees the rock ahead and Fs falls to 0.01-0.4 UCS x d while the cutter pushes the
loose chip (without cleaning it stays in front of the face). So Fs grows more
slowly than d, and the longer specimen removes the far-wall losses of the 8 mm one
at 0.4-0.5 mm; but the 12 mm block leaves 6 mm of rock ahead at the end of a cut,
too little for the deep cuts (see the size-scaled study below), so these chips are
not clean evidence of the brittle regime. Every cut is ductile to 0.9 mm; chips appear
from 1.3 mm (fine factors 5 and 10, not in every seed) or 1.8 mm (7).
``regimes --csv-in`` on each fine factor's files: d* 0.79 mm [0.50, 0.98] (5; 28
cuts, plateau eps 0.55 UCS, rms log residual 0.39), 0.90 mm [0.49, 0.94] (7; 16
cuts, 0.63 UCS, 0.31), 0.82 mm [0.62, 0.90] (10; 6 cuts, 0.93 UCS, 0.12), all
resolved. The deep branch is one chip per cut, seed-dependent, and falls faster
than sqrt(d), so the fit puts d* just below the deepest all-ductile depth. The
transition lies at about 1-2 mm at all three particle sizes: not shown to grow with
particle size, as a fixed fracture energy predicts (K ~ sqrt(E G) ~ 2.2 MPa m^0.5
whatever the particle size; the ductile length (K/eps)^2 moves only through eps,
which is not converged at fine factors 5 and 7). ``scratch_plateau_end`` on the same
files resolves no plateau end (p 0.1, 0.00025 with the force higher at the first
depth beyond, 0.5).

Size-scaled bonds (``--softening-ratio 68.6``: G of a bond between two mean fine
particles 212, 127 and 91 J/m^2 at fine factors 3, 5 and 7, the mean over a block's
bonds 246, 143-157 and 110; all-fine UCS seed 0: 81.6, 79.7, 85.0 MPa, E 38.2, 39.1,
39.9 GPa), run per fine factor K as::

    python bench/dem_cutting_study.py transition --material calibrated_ledgerwood_soft_fine \
      --softening-ratio 68.6 --seeds 0 --length-mm 6 --block-mm 12 --clean-level 0 \
      --porosity-tolerance 0.04 --fine-factors K --specimen-size-mm 12 5.5 2.6 \
      --depths-mm ... --run-seeds 0 1 2 --csv OUT.csv

(factor 3 on ``--specimen-size-mm 12 8 5 --layer-mm 8``; the 2.2-3.2 mm cuts of
factor 5 on that specimen with ``--ucs-mpa 79.7``). eps/UCS by depth, run seeds
0/1/2:

- factor 3 (0.33 mm): 0.34/0.50/0.36 (0.3 mm), 0.51/0.48/0.41 (0.45), 0.47/0.47/0.43
  (0.6), 0.40/0.37/0.43 (0.9), 0.29/0.44/0.44 (1.3), 0.46/0.33/0.40 (1.8),
  0.25/0.19/0.09 (2.2), 0.11/0.14/0.12 (2.6), 0.17/0.18/0.13 (3.2).
- factor 5 (0.20 mm): 0.46/0.54/0.51 (0.2), 0.57/0.55/0.44 (0.3), 0.53/0.48/0.49
  (0.45), 0.49/0.44/0.60 (0.6), 0.69/0.58/0.65 (0.9), 0.49/0.66/0.40 (1.3),
  0.48/0.60/0.38 (1.8), 0.14/0.19/0.19 (2.2), 0.19/0.22/0.39 (2.6), 0.17/0.16/0.12
  (3.2).
- factor 7 (0.14 mm), seeds 0/1: 0.50/0.57 (0.15), 0.62/0.57 (0.3), 0.65/0.55 (0.45),
  0.62/0.50 (0.6), 0.79/0.71 (0.9), 0.76/0.73 (1.3), 0.47/0.43 (1.8).

``regimes --csv-in``: plateau end 1.8-2.2 mm at factors 3 and 5 (resolved, p 3e-5
and 1e-6; 84 and 81 % of resamples pick that bracket; plateau eps 0.41 and 0.52
UCS), not resolved at 7 (one depth beyond the plateau); continuous d* not resolved
(3), 0.71 mm [0.53, 0.90] (5), 1.30 mm [1.04, 1.30] (7). (K/UCS)^2, with the bond G
taken as the rock's, estimates 1.35, 0.87 and 0.56 mm: the cuts do not show the
growth (and at factor 5 the bracket is where the specimen changes). Checks of the
set-up with ``scratch --profile-mm 1`` (factor 3 unless said):

- far wall: ``--specimen-size-mm 24 8 5 --layer-mm 8 --block-mm 24`` (18 mm of rock
  ahead at the end of the cut instead of 6; another packing), seeds 0/1/2:
  0.58/0.67/- (1.8 mm), 0.58/0.22/0.39 (2.2), 0.51/0.53/0.53 (2.6); factor 5
  (``--specimen-seed 2``: genesis seeds 0 and 1 leave a floater at this size), seed
  0: 0.78 (2.2), 0.78 (2.6). At 2.2 mm (factor 3) seed 0's force falls from 0.72
  to 0.27-0.33 UCS x d for 2 mm of travel, then builds to 0.93; seed 1's stays at
  0.09-0.32 for 5 mm. The shallower cuts there (factor 3, seeds 0/1/2): 0.39/0.53/0.43
  (0.45 mm), 0.49/0.27/0.36 (0.9), 0.50/0.54/0.57 (1.3), -/-/0.47 (1.8); ``regimes``
  over the 18 cuts: all on the plateau (eps 0.46 UCS, d* >= 2.6 mm), no plateau end;
- long cuts, ``--specimen-size-mm 20 8 5 --layer-mm 8 --length-mm 14 --block-mm 20``,
  seed 0, eps over the cut (and the mean Fs/(UCS d) over 2-8 mm of travel): 0.86
  (0.70) at 0.45 mm, 0.62 (0.64) at 0.9, 0.45 (0.61) at 1.3, 0.42 (0.54) at 1.8,
  0.37 (0.64) at 2.2, 0.09 (0.19) at 2.6 (a chip after 3 mm of travel; Fs stays
  below 0.2 UCS x d for the other 11 mm), 0.28 (0.42) at 3.2; factor 5 (``20 5.5
  2.6``), seeds 0/1: 0.97/0.92 (0.85/0.83) at 0.9 mm, 0.52/0.54 (0.59/0.81) at 1.3.
  Fs/(UCS d) is 0.29-0.37 in the first mm (the crushed rock then piles up in front
  of the face) and falls to 0.04-0.25 once 5.5-9 d of rock is left ahead (at 8-12
  mm of travel for 0.9-2.2 mm deep), where it stays: the whole-cut eps falls with
  depth because that tail grows, not the 2-8 mm mean.

Long blocks, the cutter face, and the similarity (2026-12-24, 2 jobs on the 2-core
machine): a softening ratio of 20 (``--softening-ratio 20``; all-fine UCS at fine factor
3 from one genesis seed, 1: 71.2 MPa, sigma_t 8.5 MPa; genesis seed 0 leaves a floater
at this size), fine factor 3, no cleaning, on one 56 x 16 mm specimen with an 11 mm fine
layer (6329 disks, genesis seed 0, porosity tolerance 0.04, made once and read back with
``--specimen FILE.npz``). Each depth d is cut on a block that leaves at least 8 d of
rock ahead at the end of the cut, over a travel of at least max(6 mm, 4 d); the mean Fs
is also taken over a steady window from max(2 mm, d) after the first contact to the end
(``--steady-mm``)::

    python bench/dem_cutting_study.py scratch --specimen big.npz \
      --material calibrated_ledgerwood_soft_fine --softening-ratio 20 --clean-level 0 \
      --layer-mm 16 --block-mm B --length-mm L --steady-mm A E --profile-mm 1 \
      --ucs-mpa 71.2 --series-dir DIR --depths-mm D --run-seeds 0 1 2 --csv OUT.csv \
      [--cutter-mm 8]

with (D, L, B) = (0.3, 6, 10), (0.6, 6, 14), (0.9, 6, 17), (1.3, 6, 17), (2.2, 9, 27),
(3.2, 13, 39), (4.5, 18, 54) mm. eps/UCS over the whole cut, run seeds 0/1/2 (the steady
window's in brackets), with the default 4 mm cutter (face 3.76 mm high): 0.49/0.52/0.54
(0.51/0.57/0.58) at 0.3 mm, 0.25/0.27/0.34 (0.29/0.24/0.37) at 0.6, 0.41/0.54/0.34
(0.38/0.57/0.34) at 0.9, 0.33/0.47/0.31 (0.31/0.55/0.30) at 1.3, 0.46/0.44/0.52
(0.48/0.47/0.56) at 2.2, 0.37/0.36/0.39 (0.36/0.36/0.39) at 3.2, 0.36/0.40/0.41 at 4.5
(the face buried: discarded; the bench now refuses a depth at or below the face); mean
Fs 11.1, 12.2, 27.5, 34.4, 74.2, 85.2 kN/m at 0.3-3.2 mm; Fn/Fs 0.45-0.57 in 16 of the 18
cuts at 0.3-3.2 mm (0.33 and 1.03 in the others); in contact 0.95-1.00; 1-1.6 min a cut
at 0.3-1.3 mm, 4 min at 2.2, 8-9 at 3.2. With ``--cutter-mm 8`` (face 7.5 mm), seeds 0/1:
0.69/0.78 (0.71/0.82) at 3.2 mm, 0.81/0.73 (0.83/0.72) at 4.5 (Fs
158/177 and 261/234 kN/m, Fn/Fs 0.41-0.48; 7 min a cut at 3.2, 16-17 at 4.5).

So without cleaning eps depends on the height of the face: at 3.2 mm it doubles (0.37 ->
0.74 UCS on the seed means) when the face is 7.5 mm high instead of 3.76. The crushed rock
piles up in front of the face (nothing removes it) and with the short face it spills
over the top: the force profiles of the 4 mm cutter at 3.2 mm rise to 0.50-0.67 UCS x d
after 1-1.5 d of travel and then fall to 0.18-0.38, where the 8 mm cutter's stay at
0.48-1.05 after the first 1.5 d. The shallow cuts (face/d >= 2.9 at 0.3-1.3 mm) may be affected less, but this
series cannot tell. What it does show: on long blocks with a face high enough, eps at
3.2-4.5 mm (10-14 mean fine diameters) is 0.69-0.81 UCS, above the 0.28-0.52 of the
shallow cuts; it does not fall with depth, so no brittle branch shows and no transition
depth is found. Without cleaning the cut is a bulldozer whose force depends on the face
height and the debris it pushes, not a clean measure of the cutting regime. The force
profile is a sawtooth at every depth (per 0.5 d of travel Fs/(UCS d) between 0.00 and
2.6 at 0.3 mm, 0.02-1.13 deeper).

Time step and speed at 0.9 mm (4 mm cutter, same block, seeds 0-2): half the time step
(``--safety 0.4``) gives eps 0.37/0.35/0.43 UCS against 0.41/0.54/0.34: -11 % [-54, +33]
(the convergence bench's Welch interval on the change of the mean: undecided at three
seeds); half the speed (``--speed-m-s 0.5``) gives 0.18/0.29/0.24: -45 % [-74, -16],
decided above 10 %: at 1 m/s this cut is not quasi-static (MSE -45 % [-71, -18]).

Similarity (``tests/dem/test_cutting_similarity.py``, `dem.cutting.specimens.
scaled_specimen`): with the brittle bond or size-scaled softening bonds (and no fixed
bond radius or length, no bond viscosity), a specimen scaled by s and cut s d deep, with
the cutter, block, cleaning zone and travel scaled too, at the same speed and pressure,
is the same run with every force times s: bit for bit at s = 2, with cleaning and mud
pressure. So for such fixed-depth cuts Fs(d; R) = R phi(d / R, geometry / R): any
transition depth of these bond laws scales with the particle size when the geometry
scales with it, and is proportional to it where the geometry (cutter, block, fine layer)
is large enough not to matter. A fixed fracture energy breaks the similarity (the scaled
copy's series-mean Fs is 3.4 times the original's, not 2): the fixed-G series above need
not scale with R. The depth series above is not a similarity series (its cutter, block
height and fine layer stay fixed while d changes), and the face height is shown to
matter, so it does not measure the change with particle size.

``brittleness --ucs-fine --fine-factor 3 --seeds 0 1 --bond-strength-factors FT
FC`` (brittle calibrated material): UCS / Brazilian sigma_t [MPa] per seed, (FT,
FC) = (1, 1): 51.4/5.6, 61.1/5.0 (UCS/sigma_t 9.2, 12.1); (3, 1): 78.6/12.3,
78.7/6.1 (6.4, 12.9); (3, 0.5): 40.7/5.8, 40.6/5.1 (7.0, 8.0); (1, 3): 60.7/6.4,
63.0/5.7 (9.5, 11.0). The ratio moves within its seed scatter: the bond
strengths do not make this material less brittle.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

import dem  # noqa: E402
from dem.calibration import build_state, ucs_test  # noqa: E402
from dem.cutting import Cleaning, Cutter, CuttingRun, PvardTool, RigidTool, summarize  # noqa: E402
from dem.cutting.specimens import load_specimen, specimen_settings  # noqa: E402
from dem.errors import DemError  # noqa: E402
from dem.genesis import GenesisSettings, make_specimen  # noqa: E402
from dem.materials import material_by_name  # noqa: E402
from dem.state import B_AREA, B_KAPPAF, B_KN, B_SIGC  # noqa: E402

MAT = None      # the material of the study (`--material`), set by `set_material`
UCS_MPA = None  # its measured UCS (mean over the calibration's seeds)


def set_material(name):
    """Use the named material (`dem.materials.MATERIALS`, or a material JSON file
    when `name` ends in .json) and its measured UCS."""
    global MAT, UCS_MPA
    if name.endswith(".json"):
        MAT = dem.materials.Material.from_json(Path(name).read_text(), source=name)
    else:
        MAT = material_by_name(name)
    UCS_MPA = float(np.mean([s["ucs_MPa"] for s in MAT.achieved["per_seed"]]))


def set_rolling_friction(mur):
    """The study's material with rolling resistance mu_r on its contacts."""
    global MAT
    MAT = MAT.replace(contact=dataclasses.replace(MAT.contact, rolling_friction=float(mur)),
                      name=f"{MAT.name}+rolling{mur:g}")


def set_fracture_energy_factor(f):
    """The study's material with its bond fracture energy G multiplied by `f`."""
    global MAT
    g = MAT.bond.fracture_energy_J_m2
    if g is None:
        raise SystemExit(f"--fracture-energy-factor: material {MAT.name} has brittle bonds "
                         "(no fracture energy); use a softening one, e.g. "
                         "calibrated_ledgerwood_soft_fine")
    MAT = MAT.replace(bond=dataclasses.replace(MAT.bond, fracture_energy_J_m2=float(g) * f),
                      name=f"{MAT.name}+G{f:g}")


def set_softening_ratio(kf):
    """The study's material with size-scaled softening bonds: one softening ratio
    kappa_f for every bond in place of one fracture energy G (`dem.params`), so a
    bond's G grows with its length as the brittle bond's energy does."""
    global MAT
    try:                                   # BondParams checks kappa_f > 1
        bond = dataclasses.replace(MAT.bond, fracture_energy_J_m2=None,
                                   softening_ratio=float(kf))
    except DemError as e:
        raise SystemExit(f"--softening-ratio {kf:g}: {e}") from None
    MAT = MAT.replace(bond=bond, name=f"{MAT.name}+kappa{kf:g}")


def bond_energy_J_m2(st):
    """Mean fracture energy of the softening bonds of a state,
    ``kappa_f sigma_c^2 / (2 kbn)`` (nan for brittle bonds). [J/m^2]"""
    F = st.bonds.F
    kf = F[B_KAPPAF]
    if not np.any(kf > 0):
        return float("nan")
    kbn = F[B_KN] / F[B_AREA]
    return float(np.mean((kf * F[B_SIGC] ** 2 / (2.0 * kbn))[kf > 0]))


def set_bond_strength_factors(ft, fc):
    """The study's material with its bond tensile strength and cohesion multiplied
    by `ft` and `fc` (not recalibrated)."""
    global MAT
    b = MAT.bond
    MAT = MAT.replace(bond=dataclasses.replace(b, tensile_strength_Pa=b.tensile_strength_Pa * ft,
                                               cohesion_Pa=b.cohesion_Pa * fc,
                                               tensile_strength_sd_Pa=b.tensile_strength_sd_Pa * ft,
                                               cohesion_sd_Pa=b.cohesion_sd_Pa * fc),
                      name=f"{MAT.name}+t{ft:g}c{fc:g}")


def fine_specimen_settings(k):
    """The calibration's specimen scaled down by `k` (same particles across)."""
    base = GenesisSettings()
    return dataclasses.replace(base, width_m=base.width_m / k, height_m=base.height_m / k,
                               r_min_m=base.r_min_m / k)


def measure_fine_ucs(k, seeds):
    """Set UCS_MPA to the study material's UCS on all-fine specimens (1/s)."""
    global UCS_MPA
    vals = []
    for seed in seeds:
        t0 = time.time()
        r = ucs_test(make_specimen(fine_specimen_settings(k), seed=seed), MAT,
                     strain_rate_per_s=1.0)
        vals.append(r.peak_stress_Pa / 1e6)
        print(f"[ucs] {MAT.name} fine (factor {k:g}) seed {seed}: UCS {vals[-1]:.1f} MPa, "
              f"E {r.youngs_modulus_Pa / 1e9:.1f} GPa, wall {time.time() - t0:.0f} s",
              flush=True)
    UCS_MPA = float(np.mean(vals))


set_material("calibrated_ledgerwood")
_SPECIMENS = {}
SAVE_SPECIMEN = None   # `--save-specimen`: where a specimen made by genesis is written
PROFILE_MM = None      # `--profile-mm`: bin of the force profile along each cut [mm]
POROSITY_TOLERANCE = None  # `--porosity-tolerance`: genesis's accepted porosity miss [-]
GAP_MIN_MM = 0.1       # shortest force-free gap counted by the profile [mm]
STEADY_MM = None       # `--steady-mm A B`: travel window of the steady-window Fs [mm]
CUTTER_MM = 4.0        # `--cutter-mm`: cutter segment length l (face height l cos 20 deg) [mm]
SERIES_DIR = None      # `--series-dir`: where each cut's time series is written


def get_specimen(name, fine_factor=None, size_mm=None, genesis_seed=0):
    """A shipped specimen, or a graded one of another fine factor and, optionally,
    another size ``(width, height, fine layer)`` in mm (genesis, `genesis_seed`,
    cached)."""
    key = (name, fine_factor, None if size_mm is None else tuple(size_mm), genesis_seed)
    if key not in _SPECIMENS:
        if name.endswith(".npz"):
            from dem.genesis import Specimen
            _SPECIMENS[key] = Specimen.from_npz(name)
        elif fine_factor is None and size_mm is None:
            _SPECIMENS[key] = load_specimen(name)
        else:
            s = specimen_settings(name)
            if fine_factor is not None:
                s = dataclasses.replace(s, fine_factor=float(fine_factor))
            if POROSITY_TOLERANCE is not None:
                s = dataclasses.replace(s, porosity_tolerance=float(POROSITY_TOLERANCE))
            if size_mm is not None:
                # mm -> m by division: 2.6 / 1e3 is the double 2.6e-3, 2.6 * 1e-3 is not,
                # and genesis is chaotic in the last bit of its inputs
                w, h, f = (float(v) / 1e3 for v in size_mm)
                s = dataclasses.replace(s, width_m=w, height_m=h, fine_layer_m=f)
            t0 = time.time()
            _SPECIMENS[key] = make_specimen(s, seed=genesis_seed)
            if SAVE_SPECIMEN:
                _SPECIMENS[key].to_npz(SAVE_SPECIMEN)
            print(f"[genesis] {name} fine factor {s.fine_factor:g}, {s.width_m * 1e3:g} x "
                  f"{s.height_m * 1e3:g} mm, fine layer {s.fine_layer_m * 1e3:g} mm, "
                  f"genesis seed {genesis_seed}: "
                  f"{_SPECIMENS[key].n_particles} particles, {time.time() - t0:.0f} s",
                  flush=True)
    return _SPECIMENS[key]


def block_state(sp, layer_m, block_m=None):
    """Top layer (and left block) of a specimen as a bonded state."""
    st = build_state(sp, MAT)
    keep = st.y_m > sp.height_m - layer_m
    if block_m is not None:
        keep &= st.x_m < block_m
    return st.subset(keep)


def cut(sp, depth_mm, speed=1.0, length_mm=6.0, layer_mm=5.0, block_mm=None,
        level=1, zone_mm=2.5, damping=None, friction=0.5, safety=0.8, every=500,
        second="up", seed=0, keep_history=True):
    """One fixed-depth cut; the summary row plus eps/UCS and the wall time."""
    block = (length_mm + 3.0) if block_mm is None else block_mm
    st = block_state(sp, layer_mm * 1e-3, block * 1e-3)
    # the run seed jitters the initial velocities only (as `build_run` does)
    st.vx_m_s[:] = np.random.default_rng(seed).normal(0.0, 1e-4, st.n)
    alpha = MAT.local_damping if damping is None else damping
    cl = None if level == 0 else Cleaning(level, zone_m=zone_mm * 1e-3, every_steps=every)
    series_path = None
    if SERIES_DIR:
        # refused before the run, never overwritten: runs of another material or set-up
        # with the same name belong in another folder
        series_path = Path(SERIES_DIR) / (
            f"cut_d{depth_mm:g}mm_seed{seed}_v{speed:g}_sf{safety:g}_len{length_mm:g}_"
            f"block{block:g}_cutter{CUTTER_MM:g}_clean{level}_n{st.n}.csv")
        if series_path.exists():
            raise SystemExit(f"--series-dir: {series_path} exists already; give another "
                             "folder")
        series_path.parent.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    run = CuttingRun(st, MAT.contact, dem.DampingParams(alpha),
                     Cutter(length_m=CUTTER_MM * 1e-3, second=second, friction=friction),
                     speed_m_s=speed, depth_m=depth_mm * 1e-3, cleaning=cl, safety=safety,
                     keep_history=keep_history)
    res = run.run(length_mm * 1e-3)
    wall = time.time() - t0
    row = summarize(res, porosity=MAT.porosity)
    if PROFILE_MM:
        row.update(chip_profile(res, depth_mm * 1e-3, st.thickness_m, PROFILE_MM * 1e-3))
    if STEADY_MM:
        row.update(steady_window(res, st.thickness_m, *STEADY_MM))
    if series_path is not None:
        res.series[["time_s", "tip_x_m", "tip_y_m", "fx_N", "fy_N", "bonds_broken"]].assign(
            depth_m=depth_mm * 1e-3, thickness_m=st.thickness_m).to_csv(series_path,
                                                                         index=False)
    row.update(depth_mm=depth_mm, seed=seed, wall_s=wall, n=st.n, dt_s=run.sim.dt_s,
               bond_energy_J_m2=bond_energy_J_m2(st),
               eps_over_ucs=row["specific_energy_Pa"] / 1e6 / UCS_MPA,
               contact_fraction=float(np.mean(res.series["fx_N"].to_numpy()
                                              [len(res.series) // 5:] > 0)))
    return row


def from_first_contact(res, thickness_m):
    """The cut's tip x [m], Fs per unit width [N/m] and in-contact flags (Fs > 0),
    from the first sample in contact on (empty arrays when the cutter never touched)."""
    x = res.series["tip_x_m"].to_numpy()
    fs = res.series["fx_N"].to_numpy() / thickness_m
    on = fs > 0
    first = int(np.argmax(on)) if on.any() else x.size
    return x[first:], fs[first:], on[first:]


def steady_window(res, thickness_m, a_mm, b_mm):
    """Mean Fs per unit width [N/m] over the travel from `a_mm` to `b_mm` after the
    first contact (`--steady-mm`: skips the start-up, where crushed rock builds up in
    front of the face, and the far-wall tail), with the travel it covers [mm]."""
    x, fs, _ = from_first_contact(res, thickness_m)
    if not x.size:
        return {"fs_steady_N": float("nan"), "steady_travel_mm": 0.0}
    u = (x - x[0]) * 1e3
    m = (u >= a_mm) & (u <= b_mm)
    cover = float(u[m].max() - u[m].min()) if m.sum() > 1 else 0.0
    return {"fs_steady_N": float(fs[m].mean()) if m.any() else float("nan"),
            "steady_travel_mm": cover}


def chip_profile(res, depth_m, thickness_m, bin_m):
    """The force along the cut (`--profile-mm`): per travel bin of `bin_m`, the mean
    and peak Fs over UCS x d and the fraction of samples in contact (Fs > 0); and over
    the cut from the first contact on: the fraction of travel in contact, the mean and
    peak Fs over UCS x d, and the force-free gaps of at least GAP_MIN_MM (count, the
    longest, their share of the travel)."""
    x, fs, on = from_first_contact(res, thickness_m)
    ref = UCS_MPA * 1e6 * depth_m          # UCS x d [N/m]
    lines = []
    for a in np.arange(x[0], x[-1], bin_m) if x.size else []:
        m = (x >= a) & (x < a + bin_m)
        if m.any():
            lines.append(f"    x {(a - x[0]) * 1e3:5.2f}-{(a - x[0] + bin_m) * 1e3:5.2f} mm "
                         f"after first contact: Fs mean {fs[m].mean() / ref:5.2f}, peak "
                         f"{fs[m].max() / ref:5.2f} UCS x d, contact {on[m].mean():.2f}")
    # force-free gaps: runs of samples out of contact, from the first sample off to the
    # first sample back on (a gap still open at the end of the cut is not counted);
    # gaps shorter than GAP_MIN_MM are sampling flicker, not chip cycles
    edges = np.flatnonzero(np.diff(np.r_[0, (~on).astype(int), 0]))
    gaps = np.array([x[b] - x[a] for a, b in zip(edges[::2], edges[1::2]) if b < x.size])
    long_ = gaps[gaps >= GAP_MIN_MM * 1e-3]
    travel = x[-1] - x[0] if x.size > 1 else float("nan")
    return {"profile_lines": lines,
            "contact_after_first": float(on.mean()) if on.size else float("nan"),
            "fs_in_contact_over_ucs_d": float(fs[on].mean() / ref) if on.any() else float("nan"),
            "fs_peak_over_ucs_d": float(fs.max() / ref) if fs.size else float("nan"),
            "gaps_n": int(long_.size),
            "gap_longest_mm": float(long_.max() * 1e3) if long_.size else 0.0,
            "gap_fraction": float(long_.sum() / travel) if long_.size else 0.0}


def print_row(tag, r):
    print(f"{tag} seed={r['seed']} d={r['depth_mm']:.2f} mm V={r['speed_m_s']:g} m/s dt={r['dt_s']:.3g} s "
          f"N={r['n']}  Fs={r['fs_mean_N'] / 1e3:8.2f} kN/m  Fn/Fs={r['fn_over_fs']:5.2f}  "
          f"eps={r['specific_energy_Pa'] / 1e6:6.1f} MPa ({r['eps_over_ucs']:.2f} UCS)  "
          f"MSE={r['mse_thesis_Pa'] / 1e6:6.1f} MPa  contact={r['contact_fraction']:.2f}  "
          f"cracks={r['crack_events']}  wall={r['wall_s']:.0f} s", flush=True)
    if "fs_steady_N" in r:
        print(f"{tag}   steady window {STEADY_MM[0]:g}-{STEADY_MM[1]:g} mm after the first "
              f"contact ({r['steady_travel_mm']:.1f} mm covered): Fs {r['fs_steady_N'] / 1e3:.2f}"
              f" kN/m, {r['fs_steady_N'] / (UCS_MPA * 1e3 * r['depth_mm']):.2f} UCS x d",
              flush=True)
    if "profile_lines" in r:
        print("\n".join(r["profile_lines"]))
        print(f"{tag}   from the first contact: in contact {r['contact_after_first']:.2f} "
              f"of the travel; Fs while in contact {r['fs_in_contact_over_ucs_d']:.2f}, "
              f"peak {r['fs_peak_over_ucs_d']:.2f} UCS x d; {r['gaps_n']} force-free gaps of "
              f">= {GAP_MIN_MM:g} mm, the longest {r['gap_longest_mm']:.2f} mm, together "
              f"{r['gap_fraction']:.2f} of the travel", flush=True)


def line_fit(d, fs):
    """Least-squares line Fs = a d + b; slope, intercept, R^2."""
    A = np.c_[d, np.ones_like(d)]
    coef = np.linalg.lstsq(A, fs, rcond=None)[0]
    r2 = 1 - np.sum((fs - A @ coef) ** 2) / np.sum((fs - fs.mean()) ** 2)
    return coef[0], coef[1], r2


def depth_table(sp, depths, tag, **kw):
    rows = []
    for d in depths:
        r = cut(sp, d, **kw)
        print_row(tag, r)
        rows.append(r)
    d = np.array(depths) * 1e-3
    fs = np.array([r["fs_mean_N"] for r in rows])
    if d.size >= 3:
        a, b, r2 = line_fit(d, fs)
        print(f"{tag} line Fs = {a / 1e6:.1f} MPa * d + {b:.0f} N/m, R^2 = {r2:.3f}; "
              f"slope/UCS = {a / 1e6 / UCS_MPA:.2f}; eps/UCS = "
              + ", ".join(f"{r['eps_over_ucs']:.2f}" for r in rows)
              + "; Fn/Fs = " + ", ".join(f"{r['fn_over_fs']:.2f}" for r in rows)
              + f" (UCS {UCS_MPA:.1f} MPa)", flush=True)
    return rows


def _kw(a):
    return dict(length_mm=a.length_mm, layer_mm=a.layer_mm, block_mm=a.block_mm,
                level=a.clean_level, zone_mm=a.zone_mm, damping=a.damping,
                friction=a.friction, keep_history=not a.reset_history)


def study_scratch(a):
    sp = get_specimen(a.specimen, fine_factor=a.specimen_fine_factor,
                      size_mm=a.specimen_size_mm, genesis_seed=a.specimen_seed)
    every = []
    for v in a.speed_m_s:
        for sf in a.safety:
            runs = [depth_table(sp, a.depths_mm, f"[{a.specimen} V={v:g} sf={sf:g}]",
                                speed=v, safety=sf, seed=seed, **_kw(a))
                    for seed in a.run_seeds]
            every += [dict(r, safety=sf) for rr in runs for r in rr]
            print_regimes(f"[{a.specimen} V={v:g} sf={sf:g}]",
                          [r["depth_mm"] * 1e-3 for rr in runs for r in rr],
                          [r["fs_mean_N"] for rr in runs for r in rr])
            if len(runs) > 1:
                for k, d in enumerate(a.depths_mm):
                    e = np.array([r[k]["eps_over_ucs"] for r in runs])
                    f = np.array([r[k]["fs_mean_N"] for r in runs]) / 1e3
                    print(f"[{a.specimen} V={v:g} sf={sf:g}] d={d:g} mm over seeds "
                          f"{a.run_seeds}: eps/UCS {e.mean():.2f} +- {e.std(ddof=1):.2f}, "
                          f"Fs {f.mean():.2f} +- {f.std(ddof=1):.2f} kN/m", flush=True)
    if a.csv:
        write_cuts_csv(a.csv, every)


def write_cuts_csv(path, rows):
    """One row per cut (summary columns, unit-suffixed), for `regimes --csv-in` and
    reports.validation.axial.fit_from_dem_cuts."""
    import pandas as pd
    t = pd.DataFrame(rows).drop(columns=["profile_lines"], errors="ignore")
    t["depth_m"] = t["depth_mm"] * 1e-3
    t["material"] = MAT.name
    t.to_csv(path, index=False)


def print_regimes(tag, depth_m, fs_N_m, n_boot=1000):
    """The two-regime fit (`dem.cutting.scratch_regimes`) and the plateau end
    (`print_plateau_end`) of the cuts, each if it can be made (at least 3, or 4,
    distinct depths; every cut touched the rock); returns both (None if not)."""
    from dem.cutting import scratch_regimes
    try:
        g = scratch_regimes(depth_m, fs_N_m, n_boot=n_boot, seed=0)
    except DemError as e:
        print(f"{tag} regimes: no fit ({e})", flush=True)
        return None, None
    d = np.asarray(depth_m, float)
    if g.transition_resolved:
        state = "resolved"
    elif g.transition_depth_m >= d.max():
        state = "NOT resolved: all cuts on the plateau (d* a lower bound)"
    elif g.transition_depth_m <= d.min():
        state = ("NOT resolved: no plateau (d* an upper bound, eps only a lower bound "
                 "beta/sqrt(d_min))")
    else:
        state = "NOT resolved: one branch alone is not rejected"
    n_ok = round(n_boot * (1 - g.unresolved_fraction))
    if g.transition_resolved:
        lo, hi = g.depth_ci_m
        boot = (f"90 % bootstrap interval {lo * 1e3:.3f}-{hi * 1e3:.3f} mm, conditional on "
                f"resolving (as {n_ok} of {n_boot} resamples do)")
    else:
        boot = f"{n_ok} of {n_boot} bootstrap resamples resolve one"
    print(f"{tag} regimes over {len(depth_m)} cuts: eps {g.intrinsic_energy_Pa / 1e6:.1f}"
          f" MPa ({g.intrinsic_energy_Pa / 1e6 / UCS_MPA:.2f} UCS), transition depth d* "
          f"{g.transition_depth_m * 1e3:.3f} mm {state}; {boot}; one-branch p "
          f"{g.one_branch_p_value:.3f}, {g.n_ductile} cuts on the plateau, rms log "
          f"residual {g.rms_log_residual:.3f}", flush=True)
    return g, print_plateau_end(tag, depth_m, fs_N_m, n_boot)


def print_plateau_end(tag, depth_m, fs_N_m, n_boot=1000):
    """The plateau-end change point (`dem.cutting.scratch_plateau_end`) of the cuts,
    if it can be made (at least 4 distinct depths and 5 cuts)."""
    from dem.cutting import scratch_plateau_end
    try:
        e = scratch_plateau_end(depth_m, fs_N_m, n_boot=n_boot, seed=0)
    except DemError as err:
        print(f"{tag} plateau end: no fit ({err})", flush=True)
        return None
    lo, hi = e.depth_ci_m
    boot = (f"90 % interval of the midpoint {lo * 1e3:.3f}-{hi * 1e3:.3f} mm"
            if np.isfinite(lo) else "no resample resolves one")
    print(f"{tag} plateau end: eps {e.plateau_energy_Pa / 1e6:.1f} MPa "
          f"({e.plateau_energy_Pa / 1e6 / UCS_MPA:.2f} UCS) on {e.n_plateau} cuts to "
          f"{e.last_plateau_depth_m * 1e3:.2f} mm, next depth {e.first_deep_depth_m * 1e3:.2f}"
          f" mm (midpoint {e.transition_depth_m * 1e3:.3f} mm), "
          f"{'resolved' if e.transition_resolved else 'NOT resolved'} (p {e.p_value:.2g}); "
          f"deep exponent {e.deep_exponent:.2f}; bootstrap: same bracket "
          f"{e.same_bracket_fraction:.2f}, none {e.unresolved_fraction:.2f}, {boot}; "
          f"rms log residual {e.rms_log_residual:.3f}", flush=True)
    return e


def study_regimes(a):
    """`regimes --csv-in A.csv [B.csv ...]`: the two-regime fit of cuts written by
    `scratch --csv`, per file and over all of them (UCS from --ucs-mpa)."""
    import pandas as pd
    if not a.csv_in:
        raise SystemExit("regimes needs --csv-in FILE.csv [...] (written by scratch --csv)")
    tables = []
    for name in a.csv_in:
        t = pd.read_csv(name)
        col = a.fs_column
        missing = {"depth_m", col} - set(t.columns)
        if missing:
            raise SystemExit(f"{name}: no column(s) {sorted(missing)}; is it a scratch --csv file?")
        print_regimes(f"[{name}] {col}", t["depth_m"].to_numpy(), t[col].to_numpy())
        tables.append(t)
    if len(tables) > 1:
        t = pd.concat(tables)
        mats = sorted(set(t["material"].astype(str))) if "material" in t else []
        if len(mats) > 1:
            raise SystemExit(f"regimes: the files hold different materials {mats}; fit "
                             "them one by one")
        if "n" in t and t["n"].nunique() > 1:
            # e.g. deep cuts on a deeper specimen: the change of specimen lands on a depth
            by = {int(n): sorted(set(g["depth_mm"].round(3))) for n, g in t.groupby("n")}
            print(f"[all files] note: the cuts are on blocks of {len(by)} particle counts "
                  f"(count: depths [mm]) {by}; a change of specimen (or of block length) is "
                  "confounded with the depths it covers", flush=True)
        print_regimes(f"[all files] {col}", t["depth_m"].to_numpy(), t[col].to_numpy())


def study_speed(a):
    sp = get_specimen(a.specimen)
    for d in a.depths_mm:
        rows = []
        for v in a.speed_m_s:
            r = cut(sp, d, speed=v, **_kw(a))
            print_row(f"[speed {a.specimen}]", r)
            rows.append(r)
        print(f"[speed] d={d:g} mm: " + ", ".join(
            f"{r['speed_m_s']:g} m/s -> {r['specific_energy_Pa'] / 1e6:.1f} MPa"
            for r in rows), flush=True)


def study_transition(a):
    """Per fine factor: the UCS of all-fine specimens (genesis seeds --seeds), a graded
    specimen re-made at that fine factor (``--specimen-size-mm``, ``--specimen-seed``),
    the depth series over the run seeds, and the two-regime fit
    (`dem.cutting.scratch_regimes`); then d* against the mean fine diameter.
    ``--csv`` writes one row per cut (with its fine factor and UCS)."""
    out, every = [], []
    for k in a.fine_factors:
        if a.ucs_mpa is None:
            measure_fine_ucs(k, a.seeds)
        sp = get_specimen(a.specimen, fine_factor=k, size_mm=a.specimen_size_mm,
                          genesis_seed=a.specimen_seed)
        rmean = 0.5 * (1 + 1.8) * 0.35 / k      # Ledgerwood's R_min 0.35 mm, R_max/R_min 1.8
        tag = f"[transition k={k:g} mean fine diameter {2 * rmean:.3f} mm]"
        rows = [r for seed in a.run_seeds
                for r in depth_table(sp, a.depths_mm, tag, speed=a.speed_m_s[0], seed=seed,
                                     **_kw(a))]
        g, e = print_regimes(tag, [r["depth_mm"] * 1e-3 for r in rows],
                             [r["fs_mean_N"] for r in rows])
        out.append((k, 2 * rmean, UCS_MPA, g, e))
        every += [dict(r, fine_factor=k, ucs_MPa=UCS_MPA) for r in rows]
    if a.csv:
        write_cuts_csv(a.csv, every)
    print("[transition] fine factor, mean fine diameter [mm], UCS [MPa], plateau eps/UCS, "
          "d* [mm] (90 % interval when resolved); plateau end: bracket [mm], midpoint "
          "(90 % interval):")
    for k, dm, ucs, g, pe in out:
        if g is None:
            print(f"  {k:g}, {dm:.3f}, {ucs:.1f}: no fit")
            continue
        e = g.intrinsic_energy_Pa / 1e6 / ucs
        if g.transition_resolved:
            lo, hi = g.depth_ci_m
            fit = (f"{g.transition_depth_m * 1e3:.3f} ({lo * 1e3:.3f}-{hi * 1e3:.3f})")
        else:
            fit = f"not resolved (fit at {g.transition_depth_m * 1e3:.3f})"
        if pe is None:
            end = "no plateau-end fit"
        elif pe.transition_resolved:
            lo, hi = pe.depth_ci_m
            end = (f"{pe.last_plateau_depth_m * 1e3:.2f}-{pe.first_deep_depth_m * 1e3:.2f}, "
                   f"{pe.transition_depth_m * 1e3:.3f} ({lo * 1e3:.3f}-{hi * 1e3:.3f})")
        else:
            end = "plateau end not resolved"
        print(f"  {k:g}, {dm:.3f}, {ucs:.1f}, {e:.2f}, {fit}; {end}")


def study_convergence(a):
    d = a.depths_mm[0]
    v = a.speed_m_s[0]
    base_k, fine_k = a.fine_factors[0], a.fine_factors[-1]
    sp = get_specimen(a.specimen, fine_factor=None if base_k == 3 else base_k)
    spf = get_specimen(a.specimen, fine_factor=fine_k)
    cases = [("default", sp, dict(speed=v, safety=0.8)),
             (f"finer particles (k={fine_k:g})", spf, dict(speed=v, safety=0.8)),
             ("half speed", sp, dict(speed=v / 2, safety=0.8)),
             ("half time step", sp, dict(speed=v, safety=0.4))]
    rows = []
    for name, s, kw in cases:
        r = cut(s, d, **kw, **_kw(a))
        print_row(f"[convergence {name}]", r)
        rows.append((name, r))
    ref = rows[0][1]
    print(f"[convergence] d={d:g} mm, V={v:g} m/s: change against the default")
    for name, r in rows[1:]:
        print(f"  {name:28s} Fs {100 * (r['fs_mean_N'] / ref['fs_mean_N'] - 1):+6.1f} %  "
              f"MSE {100 * (r['mse_thesis_Pa'] / ref['mse_thesis_Pa'] - 1):+6.1f} %  "
              f"eps {100 * (r['specific_energy_Pa'] / ref['specific_energy_Pa'] - 1):+6.1f} %")


def study_finesize(a):
    coarse = load_specimen("ledgerwood_seed0")
    k = a.fine_factor
    base = GenesisSettings()
    cases = [("coarse 25 x 50 mm, R_min 0.35 mm, seed 0", coarse)]
    small = fine_specimen_settings(k)
    for seed in a.seeds:
        cases.append((f"fine {small.width_m * 1e3:.2f} x {small.height_m * 1e3:.2f} mm, "
                      f"R_min {small.r_min_m * 1e3:.3f} mm, seed {seed}",
                      make_specimen(small, seed=seed)))
    if a.full:
        full = dataclasses.replace(base, r_min_m=base.r_min_m / k)
        cases.append((f"fine 25 x 50 mm, R_min {full.r_min_m * 1e3:.3f} mm",
                      make_specimen(full, seed=0)))
    ref = None
    fine = []
    for name, sp in cases:
        t0 = time.time()
        r = ucs_test(sp, MAT, strain_rate_per_s=1.0)
        ucs, E = r.peak_stress_Pa / 1e6, r.youngs_modulus_Pa / 1e9
        ref = ref or (ucs, E)
        if name.startswith("fine"):
            fine.append((ucs, E))
        print(f"[finesize] {name}: N={sp.n_particles}  UCS={ucs:.1f} MPa "
              f"({100 * (ucs / ref[0] - 1):+.1f} %)  E={E:.1f} GPa "
              f"({100 * (E / ref[1] - 1):+.1f} %)  nu={r.poisson_ratio:.3f}  "
              f"wall={time.time() - t0:.0f} s", flush=True)
    per = MAT.achieved["per_seed"]
    cu = np.array([p["ucs_MPa"] for p in per])
    ce = np.array([p["youngs_modulus_GPa"] for p in per])
    fu, fe = np.array(fine).T
    print(f"[finesize] coarse (calibration, {cu.size} seeds): UCS {cu.mean():.1f} +- "
          f"{cu.std(ddof=1):.1f} MPa, E {ce.mean():.1f} +- {ce.std(ddof=1):.1f} GPa; "
          f"fine ({fu.size} seeds): UCS {fu.mean():.1f} +- "
          f"{fu.std(ddof=1) if fu.size > 1 else float('nan'):.1f} MPa "
          f"({100 * (fu.mean() / cu.mean() - 1):+.1f} %), E {fe.mean():.1f} GPa "
          f"({100 * (fe.mean() / ce.mean() - 1):+.1f} %)")


def study_brittleness(a):
    """Brazilian tensile strength and the brittleness length of the bonded material."""
    from dem.calibration import brazilian_test
    if a.ucs_fine:
        # UCS and Brazilian strength on all-fine specimens (the cutting zone's radii)
        for seed in a.seeds:
            sp = make_specimen(fine_specimen_settings(a.fine_factor), seed=seed)
            t0 = time.time()
            u = ucs_test(sp, MAT, strain_rate_per_s=1.0).peak_stress_Pa / 1e6
            t = brazilian_test(sp, MAT, strain_rate_per_s=1.0).peak_stress_Pa / 1e6
            print(f"[brittleness] {MAT.name} fine (factor {a.fine_factor:g}) seed {seed}: "
                  f"UCS {u:.1f} MPa, Brazilian sigma_t {t:.1f} MPa, UCS/sigma_t {u / t:.1f} "
                  f"(wall {time.time() - t0:.0f} s)", flush=True)
        return
    sp = load_specimen("ledgerwood_seed0")
    t0 = time.time()
    bz = brazilian_test(sp, MAT, strain_rate_per_s=1.0)
    st = bz.peak_stress_Pa / 1e6
    ucs = next(p["ucs_MPa"] for p in MAT.achieved["per_seed"] if p["seed"] == 0)
    print(f"[brittleness] seed 0: Brazilian sigma_t = {st:.1f} MPa, UCS = {ucs:.1f} MPa, "
          f"UCS/sigma_t = {ucs / st:.1f}  (wall {time.time() - t0:.0f} s)")
    # P&C (2004) section 3.3: K_Ic of the bonded-particle model ~ sigma_t sqrt(pi R);
    # ductile below l = (K_Ic/UCS)^2 (Huang & Detournay): l ~ pi R (sigma_t/UCS)^2
    for k in (1.0, 2.0, 3.0):
        R = 0.5 * (1 + 1.8) * 0.35 / k
        l_mm = np.pi * R * (st / ucs) ** 2
        print(f"[brittleness] fine factor {k:g}: mean radius {R:.3f} mm, "
              f"l = pi R (sigma_t/UCS)^2 = {l_mm:.3f} mm = {l_mm / (2 * R):.2f} mean diameters")


def lattice_state(nx, ny=8, r=0.5e-3):
    """A long bonded hex-lattice block with the calibrated material's laws."""
    st = dem.State.hex_lattice(nx, ny, r, origin_m=(r, r), density_kg_m3=MAT.density_kg_m3)
    dem.bond_touching(st, MAT.bond)
    st.vx_m_s[:] = np.random.default_rng(0).normal(0.0, 1e-4, st.n)
    return st


def study_tool(a):
    """Force-controlled cuts: the mean rock force over the steady window against W."""
    sp = get_specimen(a.specimen)
    from dem.cutting.outputs import force_balance
    W = a.wob_kn * 1e3
    rows = {"rigid": [], "pvard": []}
    for seed in a.run_seeds:
        for kind in ("rigid", "pvard"):
            st = (lattice_state(a.lattice_nx) if a.lattice_nx else
                  block_state(sp, a.layer_mm * 1e-3, (a.block_mm or a.length_mm + 3.0) * 1e-3))
            st.vx_m_s[:] = np.random.default_rng(seed).normal(0.0, 1e-4, st.n)
            t = (RigidTool(W, mass_kg=a.mass_kg, cutter_mass_kg=a.cutter_mass_kg)
                 if kind == "rigid" else
                 PvardTool(W, a.stiffness_n_m, a.damping_n_s_m, mass_kg=a.mass_kg,
                           cutter_mass_kg=a.cutter_mass_kg))
            cl = None if a.clean_level == 0 else Cleaning(a.clean_level, zone_m=a.zone_mm * 1e-3)
            t0 = time.time()
            run = CuttingRun(st, MAT.contact, dem.DampingParams(MAT.local_damping),
                             Cutter(friction=a.friction), speed_m_s=a.speed_m_s[0], tool=t,
                             cleaning=cl)
            res = run.run(a.length_mm * 1e-3)
            fb = force_balance(res.series, W)
            row = summarize(res, porosity=MAT.porosity)
            rows[kind].append(fb["force_error_fraction"])
            print(f"{kind} seed={seed}: W={W:.0f} N/m  mean F_rock/W - 1 = "
                  f"{fb['force_error_fraction']:+.4f} (momentum term "
                  f"{fb['momentum_term_fraction']:+.4f}) over {fb['window_s'] * 1e3:.2f} ms, "
                  f"{fb['periods']} periods of {fb['frequency_hz']:.0f} Hz  "
                  f"DOC mean={row['doc_mean_m'] * 1e3:.3f} mm max={row['doc_max_m'] * 1e3:.3f} mm  "
                  f"Fn/Fs={row['fn_over_fs']:.2f}  MSE={row['mse_thesis_Pa'] / 1e6:.1f} MPa  "
                  f"N={st.n}  wall={time.time() - t0:.0f} s", flush=True)
    for kind, e in rows.items():
        e = np.abs(np.array(e))
        print(f"[tool] {kind}: |mean F_rock/W - 1| over seeds {a.run_seeds}: max {e.max():.4f}, "
              f"mean {e.mean():.4f}", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study", choices=["scratch", "speed", "transition", "convergence",
                                      "finesize", "brittleness", "tool", "regimes"])
    ap.add_argument("--csv-in", nargs="+", default=None,
                    help="regimes: scratch --csv files to fit together")
    ap.add_argument("--specimen", default="ledgerwood_graded_seed0")
    ap.add_argument("--material", default="calibrated_ledgerwood",
                    help="named material (dem.materials.MATERIALS), e.g. "
                         "calibrated_ledgerwood_soft")
    ap.add_argument("--depths-mm", type=float, nargs="+", default=[0.3, 0.6, 0.9, 1.2])
    ap.add_argument("--length-mm", type=float, default=6.0)
    ap.add_argument("--layer-mm", type=float, default=5.0)
    ap.add_argument("--block-mm", type=float, default=None,
                    help="keep x < this (default cut length + 3 mm)")
    ap.add_argument("--speed-m-s", type=float, nargs="+", default=[1.0])
    ap.add_argument("--safety", type=float, nargs="+", default=[0.8],
                    help="fractions of the critical time step (convergence in dt)")
    ap.add_argument("--damping", type=float, default=None,
                    help="local damping (default the material's 0.7)")
    ap.add_argument("--friction", type=float, default=0.5, help="cutter-rock friction")
    ap.add_argument("--clean-level", type=int, default=1, help="0: no cleaning")
    ap.add_argument("--zone-mm", type=float, default=2.5)
    ap.add_argument("--fine-factors", type=float, nargs="+", default=[2.0, 3.0])
    ap.add_argument("--fine-factor", type=float, default=3.0)
    ap.add_argument("--full", action="store_true")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2],
                    help="finesize, --ucs-fine, brittleness --ucs-fine, transition: genesis "
                         "seeds of the all-fine specimens")
    ap.add_argument("--csv", default=None, help="scratch, transition: write one row per cut here")
    ap.add_argument("--run-seeds", type=int, nargs="+", default=[0],
                    help="scratch: seeds of the initial velocity jitter")
    ap.add_argument("--wob-kn", type=float, default=3.0,
                    help="tool: static load W per metre of the 2D cut [kN/m]")
    ap.add_argument("--mass-kg", type=float, default=0.05,
                    help="tool: effective drill-string mass M per metre [kg]")
    ap.add_argument("--cutter-mass-kg", type=float, default=0.01, help="tool: cutter mass m [kg]")
    ap.add_argument("--stiffness-n-m", type=float, default=2e6, help="tool: pVARD K [N/m]")
    ap.add_argument("--damping-n-s-m", type=float, default=50.0, help="tool: pVARD C [N s/m]")
    ap.add_argument("--lattice-nx", type=int, default=0,
                    help="tool study on a long bonded hex lattice of this many columns")
    ap.add_argument("--specimen-fine-factor", type=float, default=None,
                    help="scratch: the specimen re-made by genesis (--specimen-seed) with "
                         "this fine factor (default: the shipped one)")
    ap.add_argument("--specimen-seed", type=int, default=0,
                    help="scratch, transition: genesis seed of a re-made specimen (genesis refuses a "
                         "packing whose porosity misses its band: try another seed)")
    ap.add_argument("--porosity-tolerance", type=float, default=None,
                    help="scratch, transition: accept a re-made graded specimen (not the "
                         "all-fine UCS specimens) whose 2D porosity misses genesis's target "
                         "by up to this (default GenesisSettings' 0.02; "
                         "graded packings 12 mm wide pack to 0.13-0.14)")
    ap.add_argument("--specimen-size-mm", type=float, nargs=3, default=None,
                    metavar=("WIDTH", "HEIGHT", "FINE_LAYER"),
                    help="scratch, transition: the specimen re-made by genesis "
                         "(--specimen-seed) at this size")
    ap.add_argument("--rolling-friction", type=float, default=None,
                    help="rolling friction mu_r of the contacts (ContactParams."
                         "rolling_friction); the UCS is then measured at the cutting "
                         "zone's resolution (as --ucs-fine)")
    ap.add_argument("--ucs-fine", action="store_true",
                    help="compare eps with the UCS measured on all-fine specimens "
                         "(fine factor --fine-factor, genesis seeds --seeds) instead of "
                         "the calibration's")
    ap.add_argument("--save-specimen", default=None,
                    help="write a specimen made by genesis here (.npz; --specimen FILE.npz "
                         "reads it back)")
    ap.add_argument("--reset-history", action="store_true",
                    help="contacts restart their shear forces from 0 at each cleaning "
                         "(CuttingRun(keep_history=False), the behaviour up to cache "
                         "version 4, under which the figures above were measured unless "
                         "said otherwise)")
    ap.add_argument("--ucs-mpa", type=float, default=None,
                    help="compare eps with this UCS [MPa] (one measured before) instead")
    ap.add_argument("--profile-mm", type=float, default=None,
                    help="scratch: print each cut's force profile along the travel in bins "
                         "of this length [mm], and its force-free gaps (chip cycles)")
    ap.add_argument("--fracture-energy-factor", type=float, default=None,
                    help="multiply the material's bond fracture energy G by this factor "
                         "(not recalibrated: measure the UCS with --ucs-fine or give "
                         "--ucs-mpa)")
    ap.add_argument("--softening-ratio", type=float, default=None, metavar="KF",
                    help="size-scaled softening bonds: this softening ratio kappa_f for "
                         "every bond instead of the material's one fracture energy G (a "
                         "bond's G then grows with its length; not recalibrated)")
    ap.add_argument("--bond-strength-factors", type=float, nargs=2, default=None,
                    metavar=("FT", "FC"),
                    help="multiply the bond tensile strength by FT and the cohesion by FC "
                         "(not recalibrated; brittleness --ucs-fine measures the result)")
    ap.add_argument("--steady-mm", type=float, nargs=2, default=None, metavar=("A", "B"),
                    help="scratch, transition: also report the mean Fs over the travel "
                         "from A to B mm after the first contact (fs_steady_N; regimes "
                         "--fs-column fs_steady_N fits it)")
    ap.add_argument("--series-dir", default=None,
                    help="scratch, transition: write each cut's time series (tip path, "
                         "forces, bonds broken) as CSV into this folder")
    ap.add_argument("--fs-column", default="fs_mean_N",
                    help="regimes: the force column to fit (fs_mean_N, or fs_steady_N "
                         "from --steady-mm) [N/m]")
    ap.add_argument("--cutter-mm", type=float, default=4.0,
                    help="scratch, transition: cutter segment length l [mm] (the face is "
                         "l cos 20 deg high: 3.76 mm at the default 4 mm; a cut deeper than "
                         "the face buries it, and the run is refused)")
    a = ap.parse_args()
    global SAVE_SPECIMEN, UCS_MPA, PROFILE_MM, POROSITY_TOLERANCE, STEADY_MM, SERIES_DIR
    global CUTTER_MM
    CUTTER_MM = a.cutter_mm
    face = Cutter(length_m=CUTTER_MM * 1e-3).face_height_m * 1e3   # the cut()'s cutter
    if a.study in ("scratch", "transition", "speed", "convergence") and a.depths_mm and \
            max(a.depths_mm) >= face:
        raise SystemExit(f"--depths-mm {max(a.depths_mm):g}: deeper than the cutter face "
                         f"({face:.2f} mm high with --cutter-mm {CUTTER_MM:g}); the rock "
                         "would pass over it: give a longer --cutter-mm")
    SAVE_SPECIMEN = a.save_specimen
    SERIES_DIR = a.series_dir
    if a.steady_mm is not None:
        lo, hi = a.steady_mm
        if not (0 <= lo < hi):
            raise SystemExit(f"--steady-mm {lo:g} {hi:g}: need 0 <= A < B")
        STEADY_MM = (lo, hi)
    POROSITY_TOLERANCE = a.porosity_tolerance
    PROFILE_MM = a.profile_mm
    set_material(a.material)
    if a.fracture_energy_factor is not None:
        set_fracture_energy_factor(a.fracture_energy_factor)
    if a.bond_strength_factors is not None:
        set_bond_strength_factors(*a.bond_strength_factors)
    if a.rolling_friction is not None:
        set_rolling_friction(a.rolling_friction)
    if a.softening_ratio is not None:
        if a.fracture_energy_factor is not None:
            raise SystemExit("--softening-ratio replaces the fracture energy: give it or "
                             "--fracture-energy-factor, not both")
        set_softening_ratio(a.softening_ratio)
    if a.profile_mm is not None and not a.profile_mm > 0:
        raise SystemExit(f"--profile-mm {a.profile_mm:g}: the bin must be > 0 mm")
    modified = (a.rolling_friction is not None or a.fracture_energy_factor is not None
                or a.bond_strength_factors is not None or a.softening_ratio is not None)
    if a.study == "regimes":
        # a refit of written cuts: no DEM run, the UCS is given or the calibration's
        if a.ucs_fine or modified:
            raise SystemExit("regimes refits --csv-in files: give the UCS with --ucs-mpa "
                             "(--ucs-fine and material modifiers run no DEM here)")
        if a.ucs_mpa is not None:
            UCS_MPA = float(a.ucs_mpa)
        print(f"regimes: eps compared with UCS {UCS_MPA:.1f} MPa", flush=True)
        return study_regimes(a)
    if a.study == "brittleness":
        if modified and not a.ucs_fine:
            # the calibration's UCS belongs to the unmodified material
            raise SystemExit("brittleness of a modified material (--rolling-friction, "
                             "--fracture-energy-factor, --bond-strength-factors, "
                             "--softening-ratio) needs --ucs-fine: its UCS is measured there")
    elif a.study == "transition":
        # the UCS belongs to each fine factor: measured per factor in the study
        if a.ucs_mpa is not None:
            if len(a.fine_factors) != 1:
                raise SystemExit("transition: --ucs-mpa is one fine factor's UCS; give one "
                                 "--fine-factors value with it, or leave it out to measure "
                                 "each factor's")
            UCS_MPA = float(a.ucs_mpa)
    elif a.ucs_mpa is not None:
        UCS_MPA = float(a.ucs_mpa)
    elif a.ucs_fine or modified:
        # a modified material is compared with its own UCS, never the calibration's
        measure_fine_ucs(a.fine_factor, a.seeds)
    ucs = ("measured per fine factor" if a.study == "transition" and a.ucs_mpa is None
           else f"{UCS_MPA:.1f} MPa")
    g = (f"softening ratio {MAT.bond.softening_ratio:g} (size-scaled G)"
         if MAT.bond.softening_ratio is not None
         else f"fracture energy {MAT.bond.fracture_energy_J_m2} J/m^2")
    print(f"material {MAT.name} (UCS {ucs}, {g})", flush=True)
    {"scratch": study_scratch, "speed": study_speed, "transition": study_transition,
     "convergence": study_convergence, "finesize": study_finesize,
     "brittleness": study_brittleness,
     "tool": study_tool}[a.study](a)


if __name__ == "__main__":
    main()
