# Controller settings for the end-to-end smoke run in the vcan guest (tools/vm/vcan-smoke).
# The guest is software-emulated on a shared host: it keeps 250 Hz on average but stalls for
# 100+ ms now and then, so the loop runs at the bus rate and the stale-feedback bound is wide.
backend: can
rate_hz: 250
realtime:
  lock_memory: false
  fifo_priority: 0      # one vCPU: a FIFO loop would starve the emulated drives' process
overrun:
  max_consecutive: 1000
safety:
  feedback_timeout_cycles: 125
