# Scenario overlay (tf_core.overlay): controller weights for any scenario.
format: tf-overlay/1
description: 'tf-tune: the law''s weights found by search, one set per scenario class
  as the paper has (Eq. 52 class: nominal, cases 1-2; model error, with the model-error
  estimate; wind class: wind0, wind600, a gain schedule over the paper''s wind weights)'
controller:
  delta: 0.0075
  q_h: 7363.796664410581
  q_v: 1.0
  q_gamma: 1.0
  r_eta: 0.001
  r_alpha: 0.2
scenarios:
  wind0:
    delta: 0.0025
    q_h: 500000.0
    q_v: 1.0
    q_gamma: 2.0
    r_eta: 0.001
    r_alpha: 0.2
    far_delta: 0.0031305538871935486
    far_q_h: 711946.5603300758
    far_q_v: 44.26340014049617
    far_q_gamma: 86.60457311078268
    far_r_eta: 0.002549973689261061
    far_r_alpha: 1.6707194017325624
    schedule_near_ft: 27.953979914790033
    schedule_far_ft: 102.15516813670556
  wind600:
    delta: 0.0025
    q_h: 500000.0
    q_v: 1.0
    q_gamma: 2.0
    r_eta: 0.001
    r_alpha: 0.2
    far_delta: 0.0031305538871935486
    far_q_h: 711946.5603300758
    far_q_v: 44.26340014049617
    far_q_gamma: 86.60457311078268
    far_r_eta: 0.002549973689261061
    far_r_alpha: 1.6707194017325624
    schedule_near_ft: 27.953979914790033
    schedule_far_ft: 102.15516813670556
  model_error:
    delta: 0.0024889469079135422
    q_h: 14240.940509957856
    q_v: 19.680582586698026
    q_gamma: 1.136550539444016
    r_eta: 0.0007916872251199788
    r_alpha: 0.042128730174360564
    bias_time_constant_s: 0.1
tuning:
  controller:
    study: tf-tune
    trial: 1
    trials: 18
    score: 511010.30910318997
    contacts: 0
    worst_undershoot_ft: 107.13810347743362
    mean_settling_ft: 29649.875544663733
  wind:
    study: tf-tune (--scenario wind0 wind600 --dispersed 0 --schedule --seed 41)
    trial: 158
    trials: 194
    contacts: 0
    worst_undershoot_ft: 24.618433117544576
    terminal_violations: 0.0
    mean_settling_ft: 8265.360681817932
    note: 'a gain schedule (tf_core.schedule): the paper''s wind weights within schedule_near_ft
      of the reference, the far_* weights from schedule_far_ft on; before 2026-12-24
      one soft set (trial 21 of a 25-trial study: delta 0.00749, q_h 2845), which
      ended 7.05 ft high at x_f'
  model_error:
    study: tf-tune (--scenario model_error --dispersed 0 --bias-time-constant 0.1
      --seed 31)
    trial: 185
    trials: 200
    contacts: 0
    worst_undershoot_ft: 0.43673024161802554
    mean_settling_ft: 6766.803696553033
    terminal_violations: 0.0
    note: the law with the model-error estimate (tf_core.model_error_aware, not in
      the paper); without it 403 trials found no set within 50 ft whose terminal errors
      were no worse than the paper gains'
