scenario_file: /work/main/routes/highway.yaml
scenario:
  name: highway
  network:
    file: ../networks/ring-r200-lefthand.net.xml
    driving_side: left
  traffic:
    traveling:
      speed_kmh: 90.0
      density_per_km:
      - 8.0
      - 16.0
    passing:
      speed_kmh: 130.0
      density_per_km:
      - 3.0
      - 8.0
  ego:
    start:
      lane: traveling
      position_m: random
      speed_kmh:
      - 80.0
      - 110.0
    action_scale:
      accel_x: 3.0
      accel_y: 6.0
    vehicle: {}
  episode:
    length_s: 200.0
    step_length_s: 0.1
  reward: highway-paper
  seed: 0
reward:
  name: highway-paper
  gamma: 0.99
  terms:
  - item: speed_kmh
    function: asymmetric_target
    params:
      o: 110.0
      alpha_below: 2000.0
      alpha_above: 1000.0
  - item: lane_offset
    function: two_targets
    params:
      o1: -0.5
      o2: 0.5
      alphas:
      - 0.05
      - 0.04
      - 0.04
      - 0.05
      k1: 0.95
      k2: 0.9
  - item: accel_x
    function: band
    params:
      tau_low: -1.0
      tau_high: 1.0
      alpha_low: 30.0
      alpha_high: 30.0
  - item: accel_y
    function: band
    params:
      tau_low: -5.0
      tau_high: 5.0
      alpha_low: 30.0
      alpha_high: 30.0
  - item: risk
    function: target
    params:
      o: 0.0
      alpha: 0.1
training_reward:
  name: highway-edge-margin
  gamma: 0.99
  terms:
  - item: speed_kmh
    function: asymmetric_target
    params:
      o: 110.0
      alpha_below: 2000.0
      alpha_above: 1000.0
  - item: lane_offset
    function: two_targets
    params:
      o1: -0.5
      o2: 0.5
      alphas:
      - 0.05
      - 0.04
      - 0.04
      - 0.05
      k1: 0.95
      k2: 0.9
  - item: accel_x
    function: band
    params:
      tau_low: -1.0
      tau_high: 1.0
      alpha_low: 30.0
      alpha_high: 30.0
  - item: accel_y
    function: band
    params:
      tau_low: -5.0
      tau_high: 5.0
      alpha_low: 30.0
      alpha_high: 30.0
  - item: risk
    function: target
    params:
      o: 0.0
      alpha: 0.1
  - item: edge_margin_m
    function: lower_threshold
    params:
      tau: 0.5
      alpha: 0.05
agent_file: /work/main/agents/a3c-road-frame.yaml
versions:
  python: 3.11.7
  torch: 2.13.0+cpu
  numpy: 2.4.6
  gymnasium: 1.4.0
  sumo_rl_drive: 0.1.0
  sumolib: 1.28.0
agent:
  hidden_sizes:
  - 500
  - 500
  variance_offset: 0.04
  gamma: 0.99
  t_max: 40
  lr_actor: 0.0002
  lr_critic: 0.0005
  rmsprop_alpha: 0.99
  rmsprop_eps: 0.1
  entropy_beta: 0.0001
  max_grad_norm: 40.0
  value_loss_coef: 0.5
  checkpoint_every: 20000
  report_every: 5000
  training_reward: highway-edge-margin
  action_frame: road
train:
  steps: 10000000
  workers: 2
  seed: 7
  resume: false
  resumed_from_step: 0
  start_method: spawn
  out_dir: runs/road-frame
env:
  factory: sumo_rl_drive.training.EnvFactory
  obs_size: 54
  action_size: 2
