# The simulator on the backbone: router, recorder, `surrogate sim` (MuJoCo, headless with EGL).
#   surrogate up compose/sim.yaml
#   surrogate up compose/sim.yaml --duration 10
# Format: docs/deployment.md.
name: sim
description: Zenoh router, MCAP recorder, the MuJoCo simulator, its head camera and vision.
env:
  SURROGATE_LOG: INFO
  MUJOCO_GL: "${MUJOCO_GL:-egl}"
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
  sim:
    description: MuJoCo iCub world; publishes sim/clock, joint states, sim/state, wrenches, truth
    command: [surrogate, sim]
    depends_on: [router, recorder]
    ready: {timeout_s: 60}   # loading the iCub model and the scene takes a few seconds
    restart: {policy: on-failure, backoff_initial_s: 0.5, backoff_max_s: 5, max_restarts: 5}
    stop_timeout_s: 5
  camera:
    description: the RGB-D head camera rendered from sim/state (sim/camera/*)
    command: [surrogate, camera]
    depends_on: [router, recorder, sim]
    ready: {timeout_s: 60}
    restart: {policy: on-failure, backoff_initial_s: 0.5, backoff_max_s: 5, max_restarts: 5}
  vision:
    description: detections, RGB-D SLAM and the object memory from the head camera (vision/*)
    command: [surrogate, vision]
    depends_on: [router, recorder, sim, camera]
    ready: {timeout_s: 60}
    restart: {policy: on-failure, backoff_initial_s: 0.5, backoff_max_s: 5, max_restarts: 5}
