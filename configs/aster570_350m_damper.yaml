# Aster 570 span of issue 12 with one Stockbridge damper 1 m from the clamp: a wind-speed
# study at the lock-in mode of 1 m/s (j = 27, 5.96 Hz) in a one-mode window. With this damper
# the window's amplitude at 1 m/s, 20.58 mm, is 16 % above the converged full basis (17.71 mm
# at N = 2048; docs/performance.md Sec. 6, Aster 570 convergence in N); the lock-in mode of 2 m/s
# (j = 54, 11.92 Hz) is configs/aster570_350m_damper_2ms.yaml.
#   conductor sweep configs/aster570_350m_damper.yaml
#   conductor ebm configs/aster570_350m_damper.yaml      (the energy balance, same laws)
# Conductor: the catalogue's Aster 570 (pallas-dohl / pallas-slenderpy data, docs/ebm.md).
# Wake: the default, calibrated to the CIGRE wind power law (docs/model.md Sec. 9).
# Self-damping: the Kraus & Hagedorn (1991) power law with the Lilien k (docs/ebm.md Sec. 3),
# the same law for the EBM (ebm.damping_law).
# Damper: the published two-sided Stockbridge damper "SDM" of pallas-dohl (RTE, MPL-2.0;
# examples/stockbridge_power.py, the damper its example puts on a 350 m Aster 570 span: two
# counterweights of 2.65 and 3.115 kg on messengers of 0.15 and 0.197 m, EJ = 7.7945 N m^2,
# clamp 0.835 kg, loss factor 0.077), split exactly into its four modes (4.93, 7.97, 15.57,
# 25.27 Hz), each one of the model's single-mass dampers at the clamp (M_d = effective mass,
# K = M_d omega_k^2, C_d = viscous equivalent of the loss at the resonance), the residual mass
# as M_c (conductor_cli/model/stockbridge_reduction.py, docs/engineering.md Sec. 7).
study: aster570_350m_damper
description: Aster 570, 350 m, T = 20 % RTS, one damper at 1 m; lock-in mode 27 (1 m/s)
conductor:
  name: Aster 570
  L: 350.0
  tension_rts: 0.2
  dampers:
    - {x_s: 1.0, M_c: 0.968, M_d: 2.151, K: 2065.5, K3: 0.0, C_d: 5.127}
    - {x_s: 1.0, M_c: 0.0, M_d: 1.805, K: 4525.3, K3: 0.0, C_d: 6.951}
    - {x_s: 1.0, M_c: 0.0, M_d: 1.092, K: 10445.0, K3: 0.0, C_d: 8.213}
    - {x_s: 1.0, M_c: 0.0, M_d: 0.9424, K: 23752.0, K3: 0.0, C_d: 11.51}
model:
  beam_modes: [27]
  lock_in_mode: 27
  self_damping: kraus
  residual_modes: true     # the omitted modes at the damper (docs/model.md Sec. 12)
wind:
  speed: 1.0
continuation:
  wind_speed: [0.95, 1.05]
ebm:
  wind_law: cigre
  damping_law: kraus
  wind_speed: [0.95, 1.05]
  points: 5
plot:
  x: wind_speed
  y: amplitude_mm
