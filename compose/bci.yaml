# The BCI loop on the backbone: a scripted simulated user attends stimuli offered by the UI,
# EEG is synthesised from what it attends and decoded into intents.
#   surrogate up compose/bci.yaml                       # with compose/scenarios/bci_directions.yaml
#   SCENARIO=compose/scenarios/bci_can.yaml surrogate up compose/bci.yaml
# Without the simulator a clock source provides sim time (`only_without: [sim]`).
# Format: docs/deployment.md.
name: bci
description: Router, recorder, clock source, UI, simulated user, EEG synthesis and SSVEP decoding.
env:
  SURROGATE_LOG: INFO
  SCENARIO: "${SCENARIO:-compose/scenarios/bci_directions.yaml}"
services:
  router:
    command: [surrogate, router, --listen, "${SURROGATE_ROUTER}"]
    ready: {wait: tcp, endpoint: "${SURROGATE_ROUTER}", timeout_s: 15}
    restart: {policy: always, backoff_initial_s: 0.1, backoff_max_s: 2}
    stop_timeout_s: 3
  recorder:
    command: [surrogate, record, --directory, "${SURROGATE_RECORDINGS:-recordings}", --metadata-file, "${SURROGATE_STACK_FILE}"]
    depends_on: [router]
    restart: {policy: on-failure, backoff_initial_s: 0.1, backoff_max_s: 2}
    stop_timeout_s: 10
    stop_last: true
  foxglove:
    description: live view in Foxglove (ws://localhost:8765, layout compose/foxglove/surrogate-layout.json); leave out with --except foxglove
    command: [surrogate, foxglove, --port, "${SURROGATE_FOXGLOVE_PORT:-8765}", --assets-port, "${SURROGATE_FOXGLOVE_ASSETS_PORT:-8766}"]
    depends_on: [router]
    restart: {policy: on-failure, backoff_initial_s: 0.5, backoff_max_s: 5, max_restarts: 5}
  ui:
    description: stimuli on offer (ui/stimuli) and the HMD view (ui/view)
    command: [surrogate, ui, --scenario, "${SCENARIO}", --view-rate-hz, "5"]
    depends_on: [router, recorder]
    restart: {policy: on-failure}
  eeg:
    description: 8-channel EEG synthesised from user/attention and ui/stimuli
    command: [surrogate, eeg]
    depends_on: [router, recorder]
    restart: {policy: on-failure}
  ssvep:
    description: SSVEP decoding of bci/eeg into bci/scores and bci/intent
    command: [surrogate, ssvep]
    depends_on: [router, recorder]
    restart: {policy: on-failure}
  user:
    description: the simulated user following the scenario's script (user/attention)
    command: [surrogate, user, --scenario, "${SCENARIO}", --seed, "${SEED:-0}"]
    depends_on: [ui]
    restart: {policy: on-failure}
  clock:
    description: sim/clock at real time, standing in for the simulator
    command: [python, -m, services.experiments.clock_source]
    depends_on: [ui, eeg, ssvep, user]
    ready: {token: clock_source}
    restart: {policy: on-failure}
    only_without: [sim]
