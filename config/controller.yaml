# kr210ctl controller configuration. Every key is optional (the defaults are shown); an unknown
# key, a wrong type or an out-of-range value is an error naming file:line:col.
backend: sim            # sim | can | loopback
rate_hz: 1000           # control loop rate, 100 .. 4000 [Hz]

realtime:               # best effort: each step is logged as granted or refused
  lock_memory: true     # mlockall(MCL_CURRENT | MCL_FUTURE)
  fifo_priority: 80     # SCHED_FIFO priority 1..99 (0 = stay SCHED_OTHER)
  cpu: -1               # pin the control thread to this CPU; -1 = no pinning
  prefault_stack_bytes: 262144

overrun:
  max_consecutive: 50   # this many overruns in a row latch a fault

safety:
  following_error_rad: 0.05     # |measured - last command|, any joint
  feedback_timeout_cycles: 10   # feedback stamp older than this many periods is stale
  position_margin_rad: 1.0e-6   # tolerance on the joint position limits
  velocity_factor: 1.05         # commanded velocity may reach factor * limit
  acceleration_factor: 1.5      # commanded acceleration may reach factor * limit

telemetry:               # written only where a command is given --telemetry FILE
  ring_capacity: 16384  # records between the control thread and the writer (power of two,
                        # 16 .. 262144; allocated only when telemetry is written)

stats:
  histogram_max_us: 2000
  histogram_bin_us: 10
