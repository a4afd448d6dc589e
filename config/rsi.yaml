# The RSI backend (backend: rsi): a KUKA KR C4 with the RobotSensorInterface option drives the
# loop. Loaded by kr210::config::load_rsi_config (config/src/rsi.cpp). Facts, sources and the
# KRC side (config/rsi/): docs/rsi.md. Must match config/rsi/kr210ctl_ethernet.xml and the RSI
# context (config/rsi/*.rsi*).

listen:
  address: 0.0.0.0   # the PC's address on the RSI subnet (the ethernet XML's <IP>)
  port: 49152        # the ethernet XML's <PORT>
sentype: KR210CTL    # the ethernet XML's <SENTYPE>: the Type of every <Sen> reply
cycle_ms: 4          # 4: RSI_ON(#ABSOLUTE, #IPO_FAST); 12: RSI_ON(#ABSOLUTE, #IPO)
ak_reference: aspos  # AK = command - the first packet's ASPos (aspos) or AIPos (aipos)

# The RSI context's AXISCORR window [deg, relative to the start position]: a correction outside it
# is refused before it is sent (a fault here, not a KRC stop). Keep these equal to the context's
# LowerLimA*/UpperLimA* (config/rsi/kr210ctl.rsix) and within its AXISCORRMON MaxA*. Shipped:
# KUKA's axis ranges (A1 +-185, A2 -140..-5, A3 -120..155, A4 +-350, A5 +-125, A6 +-350) seen
# from HOME {0, -90, 90, 0, 0, 0}, the start pose of config/rsi/kr210ctl_rsi.src. Narrow both
# files for a first day (docs/rsi.md).
axiscorr:
  lower_deg: [-185, -50, -210, -350, -125, -350]
  upper_deg: [185, 85, 65, 350, 125, 350]

# A reply that misses its cycle is always counted; `fault` also latches a fault after
# max_consecutive missed cycles in a row (the KRC itself stops at its Timeout, 100 by default).
missed_cycle:
  policy: count
  max_consecutive: 10

silence_timeout_s: 0.03       # no <Rob> this long latches rsi_silent; below the controller's
                              # feedback_timeout_cycles x cycle, or feedback_stale comes first
first_packet_timeout_s: 10.0  # activate waits this long for the KRC's first packet

# KUKA's axis angles A1..A6 (AIPos, ASPos, AK, the smartPAD) to the joints of kr210.yaml:
# q_deg = sign * A_deg + offset_deg. KUKA HOME {0, -90, 90, 0, 0, 0} maps to q = 0; the
# datasheet ranges A2 -140..-5 and A3 -120..155 map to joint_2 -50..85 and joint_3 -210..65.
# Sources: docs/rsi.md, "KUKA's axis convention".
kuka_axes:
  sign: [-1, 1, 1, -1, 1, -1]
  offset_deg: [0, 90, -90, 0, 0, 0]
