# Host simulator: one directory per subsystem, each with its own CMakeLists.txt.
#   mesh/       half-edge spring mesh, validation, rings, OBJ, generators, scenes
#   physics/    force evaluation, integrators, method 300 propagation, reference solver, stability
#   contact/    host-side contact search (broad phase) and the whole-mesh use of the core techniques
#   cutting/    face subdivision cuts
#   vbus/       the virtual CAN bus server (socketcand protocol, timing, fault injection)
#   transport/  CAN transports (socketcand client, SocketCAN, in-process loopback)
#   app/        the hapticsim application
foreach(sub mesh physics contact cutting vbus transport dds app)
  hapticsim_add_component(${sub})
endforeach()
