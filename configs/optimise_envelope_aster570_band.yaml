# conductor optimise with an envelope objective over the WHOLE band, 1-7 m/s (modes
# j = 27 ... 190): the one damper of configs/optimise_envelope_aster570.yaml (same conductor,
# damper, wake and laws; see the sources there), its position x_s in [0.5, 2] m minimising
# the largest clamp strain of the envelope. The largest strain is searched on candidate
# modes (conductor_cli/study/optimise.py, "Candidate modes"; docs/engineering.md Sec. 8):
#   conductor optimise configs/optimise_envelope_aster570_band.yaml --jobs 2
study: optimise_envelope_aster570_band
description: Aster 570, 350 m, 20 % RTS; damper position minimising the largest strain over the whole 1-7 m/s band
conductor:
  name: Aster 570
  L: 350.0
  EI: 28.28
  tension_rts: 0.2
  dampers:
    - {x_s: 1.0, M_c: 0.8, M_d: 1.7, K: 15100.0, K3: 0.0, C_d: 32.0}
wind:
  alpha: 32.68
  F: -1812.2
model:
  C_L0: 0.3
  G: 0.005365
  self_damping: noiseux
ebm:
  wind_law: cigre
  damping_law: noiseux
envelope:
  wind_speed: [1.0, 7.0]
  mode_window: 3
  margin: 1.0
  grid_step: 0.002
  weibull: {k: 2.0, c: 3.5}
optimise:
  conductor.dampers.1.x_s: [0.5, 2.0]
  objective: envelope_strain
  scan: 5
solver:
  harmonics: 5
