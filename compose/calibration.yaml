# A calibration block over the wire, recorded, for `surrogate ssvep calibrate --from FILE.mcap`:
# the HMD cues each stimulus in turn (cue-block, in place of ui), the simulated user follows the
# cues (cue-follower, in place of user), the EEG comes from the synthesizer or an LSL amplifier.
#   surrogate up compose/calibration.yaml --duration 200          # synthetic subject SEED (default 0)
#   EEG_SOURCE=lsl LSL_STREAM=MyAmp surrogate up compose/calibration.yaml --except user --duration 200
#   surrogate ssvep calibrate --from recordings/<file>.mcap --method tdca --window-s 2.0 --out tdca.npz
# A block of 6 cues per stimulus lasts ~170 s of sim time. Format: docs/deployment.md.
name: calibration
description: Router, recorder, clock source, cue block, cue follower and EEG (synthesizer or LSL).
env:
  SURROGATE_LOG: INFO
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
  eeg:
    description: bci/eeg from the synthetic subject (EEG_SOURCE=synth) or an LSL stream (EEG_SOURCE=lsl, LSL_STREAM)
    command: [surrogate, eeg, --source, "${EEG_SOURCE:-synth}", --stream, "${LSL_STREAM:-}", --subject-seed, "${SEED:-0}"]
    depends_on: [router, recorder]
    restart: {policy: on-failure}
  ui:
    description: the calibration stimuli and cues (ui/stimuli, ui/cue)
    command: [surrogate, cue-block, --seed, "${SEED:-0}"]
    depends_on: [router, recorder]
    restart: {policy: on-failure}
  user:
    description: the simulated user looking where it is cued (user/attention); leave out for a real person
    command: [surrogate, cue-follower, --seed, "${SEED:-0}"]
    depends_on: [ui]
    restart: {policy: on-failure}
  clock:
    description: sim/clock at real time, standing in for the simulator
    command: [python, -m, services.experiments.clock_source]
    depends_on: [ui, eeg, user]
    ready: {token: clock_source}
    restart: {policy: on-failure}
    only_without: [sim]
