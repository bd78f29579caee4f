# The aeolian envelope of an ACSR Drake span (issue 14): 300 m at 20 % RTS, one Stockbridge
# damper 1 m from the clamp, lock-in modes from 1 to 3 m/s (about 60 modes).
#   conductor envelope configs/drake_envelope.yaml --jobs 2
#
# Data and their sources:
# * conductor: the catalogue's Drake (D, m, rts, wire_diameter, aluminium_layers: GO 95 and
#   pallas-dohl, docs/ebm.md section 5). The catalogue has no public source for its bending
#   and axial stiffness or the wire modulus; the values below are ILLUSTRATIVE (no source):
#   replace them with the manufacturer's data. EI = 40 N m^2 stands for EI_min, EA = 6.0e7 N,
#   wire_modulus = 6.9e10 Pa.
# * damper: an ILLUSTRATIVE single-mass Stockbridge damper (no source; the published SDM
#   damper of the Aster 570 envelope is sized for that conductor).
# * basis: as configs/aster570_350m_envelope.yaml, 3-mode windows centred on each lock-in
#   orbit's frequency with the residual modes of the other sine modes (docs/model.md
#   sections 12-13).
# * wake, self-damping, wind distribution: as configs/aster570_350m_envelope.yaml (Weibull
#   ILLUSTRATIVE; the wake calibrated for Aster 570's D is used here in the same F_D,
#   alpha_D per diameter: F = -56.27 / D, alpha = 1.0148 / D with D = 28.14 mm).
study: drake_envelope
description: ACSR Drake, 300 m, 20 % RTS, one damper at 1 m; lock-in envelope 1-3 m/s
conductor:
  name: Drake
  L: 300.0
  EI: 40.0
  EA: 6.0e+7
  wire_modulus: 6.9e+10
  tension_rts: 0.2
  dampers:
    - {x_s: 1.0, M_c: 0.8, M_d: 1.7, K: 15100.0, K3: 0.0, C_d: 32.0}
wind:
  alpha: 36.06
  F: -1999.4
model:
  C_L0: 0.3
  G: 0.005365
  self_damping: noiseux
  residual_modes: true
ebm:
  wind_law: cigre
  damping_law: noiseux
envelope:
  wind_speed: [1.0, 3.0]
  weibull: {k: 2.0, c: 3.5}
solver:
  harmonics: 5
