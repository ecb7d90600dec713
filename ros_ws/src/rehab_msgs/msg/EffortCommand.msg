# Joint effort command, controller -> plant (or hardware driver).
# It answers exactly one plant step: the plant applies it only to that step.
std_msgs/Header header      # stamp: the stamp of the JointState it answers
uint64 step                 # the plant step id it answers (stamp / period)
string[] name               # joint names, as in /joint_states
float64[] effort            # joint torques [N m]
string law                  # the control law that produced it
string commander            # the node holding the plant's command claim (/rehab/claim_command)
uint64 claim                # that claim's id: the plant applies only the holder's current claim
