# The robot host of a two-host deployment (docs/deployment.md, "Two hosts"): its router, which
# the operator's router connects to over mutual TLS, the simulator and the camera. Every service
# authenticates with its own credentials; the router enforces who may publish what.
#   surrogate acl generate --out deploy --host robot=10.0.0.5 --host operator=10.0.0.7
#   SURROGATE_ROUTER_CONFIG=deploy/robot/router.json5 SURROGATE_CREDENTIALS=deploy/robot/clients \
#   SURROGATE_ZENOH_CONFIG=deploy/robot/clients/supervisor.json5 surrogate up compose/robot.yaml
name: robot
description: Robot host - router (TLS link, access control), simulator (planar base), camera.
env:
  SURROGATE_LOG: INFO
  MUJOCO_GL: "${MUJOCO_GL:-egl}"
services:
  router:
    command: [surrogate, router, --config, "${SURROGATE_ROUTER_CONFIG}"]
    ready: {wait: tcp, endpoint: "${SURROGATE_ROUTER}", timeout_s: 15}
    restart: {policy: always, backoff_initial_s: 0.1, backoff_max_s: 2}
    stop_timeout_s: 3
  sim:
    command: [surrogate, sim, --base-mode, "${SURROGATE_BASE_MODE:-planar}"]
    env: {SURROGATE_ZENOH_CONFIG: "${SURROGATE_CREDENTIALS}/sim.json5"}
    depends_on: [router]
    ready: {timeout_s: 60}
    restart: {policy: on-failure, backoff_initial_s: 0.5, backoff_max_s: 5, max_restarts: 5}
  camera:
    command: [surrogate, camera, --rate-hz, "${SURROGATE_CAMERA_HZ:-15}"]
    env: {SURROGATE_ZENOH_CONFIG: "${SURROGATE_CREDENTIALS}/camera.json5"}
    depends_on: [router, sim]
    ready: {timeout_s: 60}
    restart: {policy: on-failure, backoff_initial_s: 0.5, backoff_max_s: 5, max_restarts: 5}
