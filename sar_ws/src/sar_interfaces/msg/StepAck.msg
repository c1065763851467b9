# Lockstep handshake, published on /sim/step_ack: `node` has fully handled the simulator step
# `step` (stamped `stamp`). In lockstep the simulator advances only when every configured
# consumer has acknowledged the previous step.
string node                     # fully qualified node name, e.g. "/r1/explore"
uint64 step
builtin_interfaces/Time stamp
