# What `surrogate demo` (the README's `make demo`) runs until the drink experiment exists:
# the whole stack that is built so far, recorded to MCAP. Services whose command is not built
# yet are left out with a note (`surrogate up --skip-missing`).
#   surrogate demo                                   # 8 s of traffic, then a summary
#   surrogate up compose/demo.yaml --skip-missing    # the same stack until Ctrl-C
# Format: docs/deployment.md.
name: demo
description: Router, recorder, simulator and camera (or a clock source), UI, simulated user, EEG and SSVEP.
env:
  SURROGATE_LOG: INFO
  MUJOCO_GL: "${MUJOCO_GL:-egl}"
  SCENARIO: "${SCENARIO:-compose/scenarios/bci_directions.yaml}"
services:
  router:
    command: [surrogate, router, --listen, "${SURROGATE_ROUTER}"]
    ready: {wait: tcp, endpoint: "${SURROGATE_ROUTER}", timeout_s: 15}
    restart: {policy: always, backoff_initial_s: 0.1, backoff_max_s: 2}
    stop_timeout_s: 3
  recorder:
    # camera frames recorded at 5 per second of sim time (rgb, depth and info on the same
    # instants), the HMD view at 2 (what it offered is in ui/stimuli): the whole stack records
    # ~1.7 MB/s with the camera at its full 15 Hz (benchmarks/recording_size.py, docs/recording.md)
    command: [surrogate, record, --out, "${SURROGATE_RECORDING:-}", --directory, "${SURROGATE_RECORDINGS:-recordings}",
              --metadata-file, "${SURROGATE_STACK_FILE}", --decimate, "sim/camera/*=5", --decimate, "ui/view=2"]
    depends_on: [router]
    restart: {policy: on-failure, backoff_initial_s: 0.1, backoff_max_s: 2}
    stop_timeout_s: 10
    stop_last: true
  foxglove:
    description: live view in Foxglove (ws://localhost:8765, layout compose/foxglove/surrogate-layout.json); leave out with --except foxglove
    command: [surrogate, foxglove, --port, "${SURROGATE_FOXGLOVE_PORT:-8765}", --assets-port, "${SURROGATE_FOXGLOVE_ASSETS_PORT:-8766}"]
    depends_on: [router]
    restart: {policy: on-failure, backoff_initial_s: 0.5, backoff_max_s: 5, max_restarts: 5}
  sim:
    command: [surrogate, sim]
    depends_on: [router, recorder]
    ready: {timeout_s: 60}
    restart: {policy: on-failure, backoff_initial_s: 0.5, backoff_max_s: 5, max_restarts: 5}
  camera:
    command: [surrogate, camera]
    depends_on: [router, recorder, sim]
    ready: {timeout_s: 60}
    restart: {policy: on-failure, backoff_initial_s: 0.5, backoff_max_s: 5, max_restarts: 5}
    only_with: [sim]
  vision:
    command: [surrogate, vision]
    depends_on: [router, recorder, sim, camera]
    # its can and forearm workers load their model files first (and build them in out/ when missing)
    ready: {timeout_s: 180}
    restart: {policy: on-failure, backoff_initial_s: 0.5, backoff_max_s: 5, max_restarts: 5}
    only_with: [sim]
  ui:
    command: [surrogate, ui, --scenario, "${SCENARIO}", --view-rate-hz, "5"]
    depends_on: [router, recorder, sim]
    restart: {policy: on-failure}
  eeg:
    command: [surrogate, eeg]
    depends_on: [router, recorder]
    restart: {policy: on-failure}
  ssvep:
    command: [surrogate, ssvep]
    depends_on: [router, recorder]
    restart: {policy: on-failure}
  user:
    command: [surrogate, user, --scenario, "${SCENARIO}", --seed, "${SEED:-0}"]
    depends_on: [ui]
    restart: {policy: on-failure}
  clock:
    description: sim/clock at real time when the simulator is left out
    command: [python, -m, services.experiments.clock_source]
    depends_on: [ui, eeg, ssvep, user]
    ready: {token: clock_source}
    restart: {policy: on-failure}
    only_without: [sim]
