# A small stack for tests/test_supervisor_orphans.py: the router, the recorder, a probe and the
# clock source and a service that ignores SIGTERM, i.e. one of each kind of process `surrogate up` manages (TCP readiness, a
# stop_last service that writes a file, plain services), without the simulator's start-up time.
name: no_orphans
description: router, recorder, probe and clock source, killed with their supervisor
services:
  router:
    command: [surrogate, router, --listen, "${SURROGATE_ROUTER}"]
    ready: {wait: tcp, endpoint: "${SURROGATE_ROUTER}", timeout_s: 15}
    restart: {policy: always, backoff_initial_s: 0.1, backoff_max_s: 2}
    stop_timeout_s: 3
  recorder:
    command: [surrogate, record, --directory, "${SURROGATE_RECORDINGS:-recordings}"]
    depends_on: [router]
    stop_timeout_s: 10
    stop_last: true
  probe:
    command: [surrogate, probe]
    depends_on: [router]
  clock:
    command: [python, -m, services.experiments.clock_source]
    depends_on: [router, recorder]
    ready: {token: clock_source}
  stubborn:
    description: ignores SIGTERM, as a service that hangs while stopping; only SIGKILL ends it
    command: [python, -c, "import signal, time; signal.signal(signal.SIGTERM, signal.SIG_IGN); print('up', flush=True); time.sleep(600)"]
    ready: {wait: none}
    stop_timeout_s: 1
