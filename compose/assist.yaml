# Seed 001's two experiments as a live stack (real time, not lockstep): the simulated user pursues
# GOAL (drink or raise-arm) through the real EEG, decoder and HMD; the planner runs TASK.
#   surrogate up compose/assist.yaml                                  # drink
#   GOAL=raise-arm TASK=raise_arm DETECTORS=marker,forearm surrogate up compose/assist.yaml
# The scored, seeded, lockstep runs are `surrogate experiment drink|raise-arm` (docs/assist.md).
# Format: docs/deployment.md.
name: assist
description: Sim (planar base), camera, vision, ui --planner, goal-driven user, EEG, SSVEP, planner, walking, arm.
env:
  SURROGATE_LOG: INFO
  MUJOCO_GL: "${MUJOCO_GL:-egl}"
  GOAL: "${GOAL:-drink}"
  TASK: "${TASK:-drink}"
  DETECTORS: "${DETECTORS:-marker,can}"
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
  sim:
    command: [surrogate, sim, --base-mode, planar, --robot-x, "0.6", --robot-y, "0.2"]
    depends_on: [router, recorder]
    ready: {timeout_s: 60}
    restart: {policy: on-failure, max_restarts: 3}
  camera:
    command: [surrogate, camera]
    depends_on: [router, recorder, sim]
    ready: {timeout_s: 60}
    restart: {policy: on-failure, max_restarts: 3}
  vision:
    command: [surrogate, vision, --detectors, "${DETECTORS}", --no-slam]
    depends_on: [router, recorder, sim, camera]
    ready: {timeout_s: 60}
    restart: {policy: on-failure, max_restarts: 3}
  ui:
    command: [surrogate, ui, --planner, --view-rate-hz, "5"]
    depends_on: [router, recorder]
    restart: {policy: on-failure}
  eeg:
    command: [surrogate, eeg, --preset, typical]
    depends_on: [router, recorder]
    restart: {policy: on-failure}
  ssvep:
    command: [surrogate, ssvep, --rest-calibration-s, "20"]
    depends_on: [router, recorder]
    restart: {policy: on-failure}
  user:
    command: [surrogate, user, --goal, "${GOAL}", --start-delay-s, "22"]
    depends_on: [ui]
    restart: {policy: on-failure}
  planner:
    command: [surrogate, planner, --task, "${TASK}"]
    depends_on: [router, recorder]
    restart: {policy: on-failure}
  walking:
    command: [surrogate, walking, --planar]
    depends_on: [router, recorder]
    restart: {policy: on-failure}
  arm:
    command: [surrogate, limb, --limb, arm]
    depends_on: [router, recorder]
    ready: {timeout_s: 180}
    restart: {policy: on-failure}
