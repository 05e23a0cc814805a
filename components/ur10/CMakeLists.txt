# The UR10: everything that speaks to (or stands in for) a Universal Robots controller.
#   protocol/   pbd::ur10_protocol   RTDE v1/v2, dashboard, primary/secondary/real-time packets, URScript
#                                    command text, the RTDE client session (DDS-free, socket-free)
#   kinematics/ pbd::ur_kinematics   UR10 / UR10e standard-DH kinematics, Jacobian, damped pseudo-inverse
#   sim/        pbd::ursim_core      the simulated controller (arm model, URScript interpreter) behind
#                                    <pbd/ursim/controller.hpp>
#   server/     pbd::ursim_server    the simulator's TCP servers (29999, 30001-30004) over a Controller
#   simnode/    pbd::ursim_component the simulator as a composition component (`ursim`)
# The DDS adapters (the ur10_bridge component, the `ursim` component) are built only
# with the framework.
foreach(_sub protocol kinematics sim server bridge simnode)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${_sub}/CMakeLists.txt)
    add_subdirectory(${_sub})
  endif()
endforeach()
