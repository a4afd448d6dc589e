# OMPL 1.5 (Debian libompl-dev) has no imported target; OMPL_LIBRARIES also names Boost dev links
# the package does not pull in, so only libompl itself is linked (seen with Debian 12's 1.5.2).
find_package(ompl REQUIRED)
list(GET OMPL_LIBRARIES 0 KR210_OMPL_LIBRARY)
kr210_add_module(NAME planning PUBLIC_DEPS kr210::kinematics PRIVATE_DEPS ${KR210_OMPL_LIBRARY})
target_include_directories(kr210_planning SYSTEM PRIVATE ${OMPL_INCLUDE_DIR})
