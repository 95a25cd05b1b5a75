# The operator host of a two-host deployment (docs/deployment.md, "Two hosts"): its router,
# which connects to the robot's over mutual TLS, the recorder (it records both hosts' keys), the
# UI, the EEG, the SSVEP decoder and the simulated user.
#   SURROGATE_ROUTER_CONFIG=deploy/operator/router.json5 SURROGATE_CREDENTIALS=deploy/operator/clients \
#   SURROGATE_ZENOH_CONFIG=deploy/operator/clients/supervisor.json5 surrogate up compose/operator.yaml
name: operator
description: Operator host - router (TLS link to the robot, access control), recorder, ui, eeg, ssvep, user.
env:
  SURROGATE_LOG: INFO
  MUJOCO_GL: "${MUJOCO_GL:-egl}"
  SCENARIO: "${SCENARIO:-compose/scenarios/bci_directions.yaml}"
services:
  router:
    command: [surrogate, router, --config, "${SURROGATE_ROUTER_CONFIG}"]
    ready: {wait: tcp, endpoint: "${SURROGATE_ROUTER}", timeout_s: 15}
    restart: {policy: always, backoff_initial_s: 0.1, backoff_max_s: 2}
    stop_timeout_s: 3
  recorder:
    command: [surrogate, record, --out, "${SURROGATE_RECORDING:-}", --directory, "${SURROGATE_RECORDINGS:-recordings}",
              --metadata-file, "${SURROGATE_STACK_FILE}"]
    env: {SURROGATE_ZENOH_CONFIG: "${SURROGATE_CREDENTIALS}/recorder.json5"}
    depends_on: [router]
    restart: {policy: on-failure, backoff_initial_s: 0.1, backoff_max_s: 2}
    stop_timeout_s: 10
    stop_last: true
  ui:
    command: [surrogate, ui, --scenario, "${SCENARIO}", --view-rate-hz, "5"]
    env: {SURROGATE_ZENOH_CONFIG: "${SURROGATE_CREDENTIALS}/ui.json5"}
    depends_on: [router, recorder]
    restart: {policy: on-failure}
  eeg:
    command: [surrogate, eeg]
    env: {SURROGATE_ZENOH_CONFIG: "${SURROGATE_CREDENTIALS}/eeg.json5"}
    depends_on: [router, recorder]
    restart: {policy: on-failure}
  ssvep:
    command: [surrogate, ssvep]
    env: {SURROGATE_ZENOH_CONFIG: "${SURROGATE_CREDENTIALS}/ssvep.json5"}
    depends_on: [router, recorder]
    restart: {policy: on-failure}
  user:
    command: [surrogate, user, --scenario, "${SCENARIO}", --seed, "${SEED:-0}"]
    env: {SURROGATE_ZENOH_CONFIG: "${SURROGATE_CREDENTIALS}/user.json5"}
    depends_on: [ui]
    restart: {policy: on-failure}
