hydra:
  run:
    dir: outputs/runs/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  sweep:
    dir: /work/wt-batched/mc
    subdir: ${hydra.job.num}_${heli_slug:${hydra.job.override_dirname}}
  launcher:
    _target_: hydra_plugins.heli_plugins.batched_launcher.BatchedLauncher
    window: 32
    threads: null
  sweeper:
    _target_: hydra_plugins.heli_plugins.sweeper.HeliSweeper
    max_batch_size: null
    params: null
  help:
    app_name: ${hydra.job.name}
    header: '${hydra.help.app_name} is powered by Hydra.

      '
    footer: 'Powered by Hydra (https://hydra.cc)

      Use --hydra-help to view Hydra specific help

      '
    template: '${hydra.help.header}

      == Configuration groups ==

      Compose your configuration from those groups (group=option)


      $APP_CONFIG_GROUPS


      == Config ==

      Override anything in the config (foo.bar=value)


      $CONFIG


      ${hydra.help.footer}

      '
  hydra_help:
    template: 'Hydra (${hydra.runtime.version})

      See https://hydra.cc for more info.


      == Flags ==

      $FLAGS_HELP


      == Configuration groups ==

      Compose your configuration from those groups (For example, append hydra/job_logging=disabled
      to command line)


      $HYDRA_CONFIG_GROUPS


      Use ''--cfg hydra'' to Show the Hydra config.

      '
    hydra_help: ???
  hydra_logging:
    version: 1
    root: null
    disable_existing_loggers: false
  job_logging:
    version: 1
    root: null
    disable_existing_loggers: false
  env: {}
  mode: MULTIRUN
  searchpath: []
  callbacks:
    sweep_table:
      _target_: heli_cli.launch.callbacks.SweepTable
    release_job_configs:
      _target_: heli_cli.launch.callbacks.ReleaseJobConfigs
  output_subdir: .hydra
  overrides:
    hydra:
    - hydra.sweep.dir=/work/wt-batched/mc
    - hydra.mode=MULTIRUN
    task:
    - mc=robust
    - mc.n=3
    - controller.rbf.seed=0,1
    - sim.T=0.2
    - rerun.enabled=false
    - output.summary=false
  job:
    name: heli
    chdir: false
    override_dirname: controller.rbf.seed=0,1,mc.n=3,mc=robust,output.summary=false,rerun.enabled=false,sim.T=0.2
    id: ???
    num: ???
    config_name: config
    env_set: {}
    env_copy: []
    config:
      override_dirname:
        kv_sep: '='
        item_sep: ','
        exclude_keys: []
  runtime:
    version: 1.3.8
    version_base: '1.3'
    cwd: /work/wt-batched
    config_sources:
    - path: hydra.conf
      schema: pkg
      provider: hydra
    - path: heli_cli.conf
      schema: pkg
      provider: main
    - path: ''
      schema: structured
      provider: schema
    output_dir: ???
    choices:
      rig: none
      sensors: ideal
      scenario: paper
      mc: robust
      case: '1'
      sim: rk4
      disturbance: paper
      envelope: paper
      reference: paper
      controller: full
      controller/nominal: same
      plant: paper
      hydra/env: default
      hydra/callbacks: null
      hydra/job_logging: none
      hydra/hydra_logging: none
      hydra/hydra_help: default
      hydra/help: default
      hydra/sweeper: heli
      hydra/launcher: batched
      hydra/output: default
  verbose: false
plant:
  J_opp: 0.0215
  J_oyy: 0.0237
  M_o: 1.075
  D_opp: 0.0071
  D_oyy: 0.022
  l_o: 0.002
  K_opp: 0.022
  K_opy: 0.0221
  K_oyp: -0.0227
  K_oyy: 0.0022
  g_o: 9.8
controller:
  variant: full
  c1:
  - 10.0
  - 15.0
  c2:
  - 15.0
  - 15.0
  gamma:
  - 0.1
  - 0.1
  Gamma1: 64.0
  eta1: 0.1
  Gamma2: 1.0
  eta2: 0.05
  d0: 0.5
  j: 0.5
  rbf:
    nodes: 64
    width: 1.5
    seed: 0
    box:
      x1: 1.5
      x2: 1.0
      xd_dot: 0.7
      xd_ddot: 0.35
      alpha: 1.0
  nominal:
    J_opp: null
    J_oyy: null
    M_o: null
    D_opp: null
    D_oyy: null
    l_o: null
    K_opp: null
    K_opy: null
    K_oyp: null
    K_oyy: null
    g_o: null
  sample_time: 0.0
  delay_samples: 0
reference:
  kind: sinusoid
  offset:
  - 0.0
  - 0.0
  amplitude:
  - 1.4
  - 1.4
  omega:
  - 0.5
  - 0.5
  phase:
  - 0.0
  - 1.5707963267948966
  steps: []
  ramps: []
envelope:
  kind: sinusoid
  lower:
    kind: sinusoid
    offset:
    - -1.1
    - -1.1
    amplitude:
    - 0.4
    - 0.4
    omega:
    - 0.5
    - 0.5
    phase:
    - 0.0
    - 1.5707963267948966
  upper:
    kind: sinusoid
    offset:
    - 2.0
    - 2.0
    amplitude:
    - 0.6
    - 0.6
    omega:
    - 0.5
    - 0.5
    phase:
    - 1.5707963267948966
    - 0.0
disturbance:
  kind: sinusoid
  offset:
  - 1.5
  - 1.8
  amplitude:
  - 0.3
  - 0.9
  omega:
  - 1.0
  - 1.0
  phase:
  - 0.0
  - 1.5707963267948966
  bias:
  - 0.0
  - 0.0
  pulses: []
  noise:
    std:
    - 0.0
    - 0.0
    cutoff: 5.0
    components: 32
    seed: 0
  scale: 1.0
sim:
  integrator: rk4
  backend: numba
  T: 0.2
  dt: 0.001
  log_every: 10
  ivp_method: RK45
  rtol: 1.0e-06
  atol: 1.0e-08
  divergence_threshold: 1000000.0
saturation:
  enabled: true
  low:
  - -24.0
  - -24.0
  high:
  - 24.0
  - 24.0
initial:
  x1:
  - 0.5
  - 0.8
  x2:
  - 0.0
  - 0.0
  W: 0.0
  Dhat: 0.0
metrics:
  settle_window: 10.0
  settle_tol: 0.05
output:
  timeseries: true
  summary: false
rerun:
  enabled: false
  max_points: 20000
mc:
  'n': 3
  seed: 0
  plant_spread: 0.2
  parameters:
  - J_opp
  - J_oyy
  - M_o
  - D_opp
  - D_oyy
  - l_o
  - K_opp
  - K_opy
  - K_oyp
  - K_oyy
  disturbance_amplitude_spread: 0.2
  disturbance_phase: true
  threads: 0
  worst_by: rmse_z1
sensors:
  kind: ideal
  counts:
  - 4096
  - 8192
  noise_std:
  - 0.0
  - 0.0
  seed: 0
  rate_cutoff: 20.0
  rate_damping: 0.85
actuator:
  slew_rate: null
