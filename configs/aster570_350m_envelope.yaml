# The aeolian envelope of an AAAC Aster 570 span (issue 14): 350 m at 20 % RTS, one
# Stockbridge damper 1 m from the clamp, every lock-in mode from 1 to 7 m/s.
#   conductor envelope configs/aster570_350m_envelope.yaml --jobs 2
# Writes results/aster570_350m_envelope/: modes/<j>.csv, envelope.csv, fatigue.csv,
# envelope.png, envelope.json, manifest.json (docs/engineering.md, section 8).
#
# Data and their sources:
# * conductor: the catalogue's Aster 570 (conductor catalogue; docs/ebm.md section 5), with
#   EI = EI_min (the all-wires-slipping stiffness, the one the stress formula uses).
# * damper: the published "SDM" Stockbridge damper of RTE's pallas-dohl (MPL-2.0,
#   examples/stockbridge_power.py at commit 67ea7c1), split exactly into its four modes, each
#   one of the model's single-mass dampers at the same point (model/stockbridge_reduction.py;
#   docs/engineering.md section 7, as configs/aster570_350m_damper.yaml).
# * basis: a window of 3 modes centred on the lock-in orbit's frequency (envelope.
#   window_centre: orbit, the default; engine/orbit_window.py) with the residual modes of the
#   others (model.residual_modes, docs/model.md sections 12-13). The calibrated wake pulls the
#   orbit of mode j 0.2 (j = 27) to 3.2 (j = 163) mode spacings above the mode's frequency,
#   where the modes j + 1 ... are resonant: a window around j alone is 18 % low at 3 m/s and
#   13 % at 6 m/s against wider windows; the orbit-centred window is within 0.4 % of a
#   9-mode one (tests/test_orbit_window.py).
# * wake: the calibrated set of docs/model.md section 9 (fit of the wake oscillator's power to
#   the CIGRE law): C_L0 = 0.3, G = 0.005365, F_D = -56.27, alpha_D = 1.0148, i.e.
#   F = F_D / D = -1812.2 1/m and alpha = alpha_D / D = 32.68 1/m.
# * self-damping: the Noiseux (1992) power law (model/self_damping.py; k by the Lilien rule),
#   the same law in the model and in the EBM column.
# * wind distribution: ILLUSTRATIVE Weibull k = 2, c = 3.5 m/s (no site data).
study: aster570_350m_envelope
description: Aster 570, 350 m, 20 % RTS, one damper at 1 m; lock-in envelope 1-7 m/s
conductor:
  name: Aster 570
  L: 350.0
  EI: 28.28
  tension_rts: 0.2
  dampers:
    - {x_s: 1.0, M_c: 0.968, M_d: 2.151, K: 2065.5, K3: 0.0, C_d: 5.127}
    - {x_s: 1.0, M_c: 0.0, M_d: 1.805, K: 4525.3, K3: 0.0, C_d: 6.951}
    - {x_s: 1.0, M_c: 0.0, M_d: 1.092, K: 10445.0, K3: 0.0, C_d: 8.213}
    - {x_s: 1.0, M_c: 0.0, M_d: 0.9424, K: 23752.0, K3: 0.0, C_d: 11.51}
wind:
  alpha: 32.68
  F: -1812.2
model:
  C_L0: 0.3
  G: 0.005365
  self_damping: noiseux
  residual_modes: true
ebm:
  wind_law: cigre
  damping_law: noiseux
envelope:
  wind_speed: [1.0, 7.0]
  mode_window: 3
  margin: 1.0
  grid_step: 0.002
  weibull: {k: 2.0, c: 3.5}
solver:
  harmonics: 5
