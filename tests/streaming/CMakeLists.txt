# Every tests/streaming/*_test.cpp is part of the one test executable of this module.
file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
if(sources)
  kr210_add_test(NAME streaming_tests SOURCES ${sources} LIBS kr210::streaming kr210::config kr210::test_support Threads::Threads)
endif()
# End to end: `kr210ctl serve --backend sim` with the real-time plane and the 250 Hz circle
# example (tools/python/examples/stream_circle.py). Label sim.
if(TARGET kr210ctl)
  add_test(NAME StreamCircleSim.ServeTracksTheCircleAndStopsOnStreamTimeout
           COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/stream_circle_sim_test.py
                   $<TARGET_FILE:kr210ctl> ${PROJECT_SOURCE_DIR})
  set_tests_properties(StreamCircleSim.ServeTracksTheCircleAndStopsOnStreamTimeout
                       PROPERTIES LABELS sim TIMEOUT 180)
  # As the README runs it: from home (the wrist singularity), ended by the final flag.
  add_test(NAME StreamCircleSim.FromHomeTheFinalTargetEndsTheStreamWithoutAFault
           COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/stream_circle_sim_test.py
                   $<TARGET_FILE:kr210ctl> ${PROJECT_SOURCE_DIR} --from-home)
  set_tests_properties(StreamCircleSim.FromHomeTheFinalTargetEndsTheStreamWithoutAFault
                       PROPERTIES LABELS sim TIMEOUT 180)
endif()
