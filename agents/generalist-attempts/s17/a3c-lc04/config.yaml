scenario_file: /tmp/wt17b/routes/generalist-wide.yaml
scenario:
  name: generalist-wide
  members:
  - name: slow-r130-l1700-left
    network:
      file: ../../networks/ring-r130-l1700-lefthand.net.xml
      driving_side: left
    traffic:
      traveling:
        speed_kmh:
        - 60.0
        - 80.0
        density_per_km:
        - 0.0
        - 30.0
      passing:
        speed_kmh:
        - 100.0
        - 125.0
        density_per_km:
        - 0.0
        - 20.0
    ego:
      start:
        lane: traveling
        position_m: random
        speed_kmh:
        - 50.0
        - 90.0
      action_scale:
        accel_x: 3.0
        accel_y: 6.0
      vehicle: {}
    episode:
      length_s: 40.0
      step_length_s: 0.1
    reward: highway-paper
    seed: 0
    circuit: false
  - name: fast-r130-l1700-right
    network:
      file: ../../networks/ring-r130-l1700-righthand.net.xml
      driving_side: right
    traffic:
      traveling:
        speed_kmh:
        - 95.0
        - 110.0
        density_per_km:
        - 0.0
        - 26.0
      passing:
        speed_kmh:
        - 125.0
        - 150.0
        density_per_km:
        - 0.0
        - 20.0
    ego:
      start:
        lane: traveling
        position_m: random
        speed_kmh:
        - 85.0
        - 120.0
      action_scale:
        accel_x: 3.0
        accel_y: 6.0
      vehicle: {}
    episode:
      length_s: 40.0
      step_length_s: 0.1
    reward: highway-paper
    seed: 0
    circuit: false
  - name: mid-r160-l2600-left
    network:
      file: ../../networks/ring-r160-l2600-lefthand.net.xml
      driving_side: left
    traffic:
      traveling:
        speed_kmh:
        - 80.0
        - 95.0
        density_per_km:
        - 0.0
        - 29.0
      passing:
        speed_kmh:
        - 110.0
        - 140.0
        density_per_km:
        - 0.0
        - 20.0
    ego:
      start:
        lane: traveling
        position_m: random
        speed_kmh:
        - 70.0
        - 105.0
      action_scale:
        accel_x: 3.0
        accel_y: 6.0
      vehicle: {}
    episode:
      length_s: 40.0
      step_length_s: 0.1
    reward: highway-paper
    seed: 0
    circuit: false
  - name: slow-r160-l2600-right
    network:
      file: ../../networks/ring-r160-l2600-righthand.net.xml
      driving_side: right
    traffic:
      traveling:
        speed_kmh:
        - 60.0
        - 80.0
        density_per_km:
        - 0.0
        - 30.0
      passing:
        speed_kmh:
        - 100.0
        - 125.0
        density_per_km:
        - 0.0
        - 20.0
    ego:
      start:
        lane: traveling
        position_m: random
        speed_kmh:
        - 50.0
        - 90.0
      action_scale:
        accel_x: 3.0
        accel_y: 6.0
      vehicle: {}
    episode:
      length_s: 40.0
      step_length_s: 0.1
    reward: highway-paper
    seed: 0
    circuit: false
  - name: mid-r200-left
    network:
      file: ../../networks/ring-r200-lefthand.net.xml
      driving_side: left
    traffic:
      traveling:
        speed_kmh:
        - 80.0
        - 95.0
        density_per_km:
        - 0.0
        - 29.0
      passing:
        speed_kmh:
        - 110.0
        - 140.0
        density_per_km:
        - 0.0
        - 20.0
    ego:
      start:
        lane: traveling
        position_m: random
        speed_kmh:
        - 70.0
        - 105.0
      action_scale:
        accel_x: 3.0
        accel_y: 6.0
      vehicle: {}
    episode:
      length_s: 40.0
      step_length_s: 0.1
    reward: highway-paper
    seed: 0
    circuit: false
  - name: fast-r200-right
    network:
      file: ../../networks/ring-r200-righthand.net.xml
      driving_side: right
    traffic:
      traveling:
        speed_kmh:
        - 95.0
        - 110.0
        density_per_km:
        - 0.0
        - 26.0
      passing:
        speed_kmh:
        - 125.0
        - 150.0
        density_per_km:
        - 0.0
        - 20.0
    ego:
      start:
        lane: traveling
        position_m: random
        speed_kmh:
        - 85.0
        - 120.0
      action_scale:
        accel_x: 3.0
        accel_y: 6.0
      vehicle: {}
    episode:
      length_s: 40.0
      step_length_s: 0.1
    reward: highway-paper
    seed: 0
    circuit: false
  - name: fast-r240-l2200-left
    network:
      file: ../../networks/ring-r240-l2200-lefthand.net.xml
      driving_side: left
    traffic:
      traveling:
        speed_kmh:
        - 95.0
        - 110.0
        density_per_km:
        - 0.0
        - 26.0
      passing:
        speed_kmh:
        - 125.0
        - 150.0
        density_per_km:
        - 0.0
        - 20.0
    ego:
      start:
        lane: traveling
        position_m: random
        speed_kmh:
        - 85.0
        - 120.0
      action_scale:
        accel_x: 3.0
        accel_y: 6.0
      vehicle: {}
    episode:
      length_s: 40.0
      step_length_s: 0.1
    reward: highway-paper
    seed: 0
    circuit: false
  - name: mid-r240-l2200-right
    network:
      file: ../../networks/ring-r240-l2200-righthand.net.xml
      driving_side: right
    traffic:
      traveling:
        speed_kmh:
        - 80.0
        - 95.0
        density_per_km:
        - 0.0
        - 29.0
      passing:
        speed_kmh:
        - 110.0
        - 140.0
        density_per_km:
        - 0.0
        - 20.0
    ego:
      start:
        lane: traveling
        position_m: random
        speed_kmh:
        - 70.0
        - 105.0
      action_scale:
        accel_x: 3.0
        accel_y: 6.0
      vehicle: {}
    episode:
      length_s: 40.0
      step_length_s: 0.1
    reward: highway-paper
    seed: 0
    circuit: false
  - name: slow-r270-l2900-left
    network:
      file: ../../networks/ring-r270-l2900-lefthand.net.xml
      driving_side: left
    traffic:
      traveling:
        speed_kmh:
        - 60.0
        - 80.0
        density_per_km:
        - 0.0
        - 30.0
      passing:
        speed_kmh:
        - 100.0
        - 125.0
        density_per_km:
        - 0.0
        - 20.0
    ego:
      start:
        lane: traveling
        position_m: random
        speed_kmh:
        - 50.0
        - 90.0
      action_scale:
        accel_x: 3.0
        accel_y: 6.0
      vehicle: {}
    episode:
      length_s: 40.0
      step_length_s: 0.1
    reward: highway-paper
    seed: 0
    circuit: false
  - name: mid-r270-l2900-right
    network:
      file: ../../networks/ring-r270-l2900-righthand.net.xml
      driving_side: right
    traffic:
      traveling:
        speed_kmh:
        - 80.0
        - 95.0
        density_per_km:
        - 0.0
        - 29.0
      passing:
        speed_kmh:
        - 110.0
        - 140.0
        density_per_km:
        - 0.0
        - 20.0
    ego:
      start:
        lane: traveling
        position_m: random
        speed_kmh:
        - 70.0
        - 105.0
      action_scale:
        accel_x: 3.0
        accel_y: 6.0
      vehicle: {}
    episode:
      length_s: 40.0
      step_length_s: 0.1
    reward: highway-paper
    seed: 0
    circuit: false
  - name: slow-r115-l1400-right
    network:
      file: ../../networks/ring-r115-l1400-righthand.net.xml
      driving_side: right
    traffic:
      traveling:
        speed_kmh:
        - 60.0
        - 80.0
        density_per_km:
        - 0.0
        - 30.0
      passing:
        speed_kmh:
        - 100.0
        - 125.0
        density_per_km:
        - 0.0
        - 20.0
    ego:
      start:
        lane: traveling
        position_m: random
        speed_kmh:
        - 50.0
        - 90.0
      action_scale:
        accel_x: 3.0
        accel_y: 6.0
      vehicle: {}
    episode:
      length_s: 40.0
      step_length_s: 0.1
    reward: highway-paper
    seed: 0
    circuit: false
  - name: fast-r115-l1400-left
    network:
      file: ../../networks/ring-r115-l1400-lefthand.net.xml
      driving_side: left
    traffic:
      traveling:
        speed_kmh:
        - 95.0
        - 110.0
        density_per_km:
        - 0.0
        - 26.0
      passing:
        speed_kmh:
        - 125.0
        - 150.0
        density_per_km:
        - 0.0
        - 20.0
    ego:
      start:
        lane: traveling
        position_m: random
        speed_kmh:
        - 85.0
        - 120.0
      action_scale:
        accel_x: 3.0
        accel_y: 6.0
      vehicle: {}
    episode:
      length_s: 40.0
      step_length_s: 0.1
    reward: highway-paper
    seed: 0
    circuit: false
  - name: mid-r115-l3100-right
    network:
      file: ../../networks/ring-r115-l3100-righthand.net.xml
      driving_side: right
    traffic:
      traveling:
        speed_kmh:
        - 80.0
        - 95.0
        density_per_km:
        - 0.0
        - 29.0
      passing:
        speed_kmh:
        - 110.0
        - 140.0
        density_per_km:
        - 0.0
        - 20.0
    ego:
      start:
        lane: traveling
        position_m: random
        speed_kmh:
        - 70.0
        - 105.0
      action_scale:
        accel_x: 3.0
        accel_y: 6.0
      vehicle: {}
    episode:
      length_s: 40.0
      step_length_s: 0.1
    reward: highway-paper
    seed: 0
    circuit: false
  - name: fast-r290-l2000-right
    network:
      file: ../../networks/ring-r290-l2000-righthand.net.xml
      driving_side: right
    traffic:
      traveling:
        speed_kmh:
        - 95.0
        - 110.0
        density_per_km:
        - 0.0
        - 26.0
      passing:
        speed_kmh:
        - 125.0
        - 150.0
        density_per_km:
        - 0.0
        - 20.0
    ego:
      start:
        lane: traveling
        position_m: random
        speed_kmh:
        - 85.0
        - 120.0
      action_scale:
        accel_x: 3.0
        accel_y: 6.0
      vehicle: {}
    episode:
      length_s: 40.0
      step_length_s: 0.1
    reward: highway-paper
    seed: 0
    circuit: false
  - name: mid-r290-l2000-left
    network:
      file: ../../networks/ring-r290-l2000-lefthand.net.xml
      driving_side: left
    traffic:
      traveling:
        speed_kmh:
        - 80.0
        - 95.0
        density_per_km:
        - 0.0
        - 29.0
      passing:
        speed_kmh:
        - 110.0
        - 140.0
        density_per_km:
        - 0.0
        - 20.0
    ego:
      start:
        lane: traveling
        position_m: random
        speed_kmh:
        - 70.0
        - 105.0
      action_scale:
        accel_x: 3.0
        accel_y: 6.0
      vehicle: {}
    episode:
      length_s: 40.0
      step_length_s: 0.1
    reward: highway-paper
    seed: 0
    circuit: false
  - name: slow-r290-l3100-left
    network:
      file: ../../networks/ring-r290-l3100-lefthand.net.xml
      driving_side: left
    traffic:
      traveling:
        speed_kmh:
        - 60.0
        - 80.0
        density_per_km:
        - 0.0
        - 30.0
      passing:
        speed_kmh:
        - 100.0
        - 125.0
        density_per_km:
        - 0.0
        - 20.0
    ego:
      start:
        lane: traveling
        position_m: random
        speed_kmh:
        - 50.0
        - 90.0
      action_scale:
        accel_x: 3.0
        accel_y: 6.0
      vehicle: {}
    episode:
      length_s: 40.0
      step_length_s: 0.1
    reward: highway-paper
    seed: 0
    circuit: false
  weights:
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
  - 1.0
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
agent_file: /tmp/wt17b/agents/a3c-highway-lane-choice.yaml
evaluation: null
agent:
  hidden_sizes:
  - 500
  - 500
  variance_offset: 0.04
  initial_variance: 0.09
  gamma: 0.99
  t_max: 40
  lr_actor: 0.0002
  lr_critic: 0.0005
  rmsprop_alpha: 0.99
  rmsprop_eps: 0.001
  entropy_beta: 0.0001
  max_grad_norm: 40.0
  value_loss_coef: 0.5
  checkpoint_every: 20000
  report_every: 5000
  training_reward: highway-edge-margin
  training_guard_penalty: null
  obs_normalization: false
  action_frame: lane-choice
  lane_choice_band: 0.4
  ray_angles_deg: null
  curvature_preview_m:
  - 0.0
  - 10.0
  - 25.0
  - 50.0
  - 80.0
  - 120.0
  - 170.0
  - 230.0
  - 300.0
  lane_neighbours: true
train:
  steps: 3000000
  workers: 1
  seed: 21
  resume: false
  resumed_from_step: 0
  init_from: null
  start_method: spawn
  out_dir: /root/runs/s17/a3c-lc04
env:
  factory: sumo_rl_drive.training.HighwayEnvFactory
  obs_size: 74
  action_size: 2
versions:
  python: 3.11.7
  torch: 2.13.0+cpu
  numpy: 2.4.6
  gymnasium: 1.4.0
  sumo_rl_drive: 0.1.0
  sumolib: 1.28.0
  source_digest: 28a6426b8176d99b
