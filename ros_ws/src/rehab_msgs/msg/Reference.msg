# Desired joint trajectory sample, interpolator -> controller, evaluator.
uint8 METHOD_LSPB=0
uint8 METHOD_LINEAR=1
uint8 METHOD_PULSE_LINEAR=2
uint8 METHOD_CUBIC=3
uint8 METHOD_QUINTIC=4
uint8 METHOD_ANALYTIC=5     # closed-form trajectory (e.g. the zhang2011 circle through IK)
uint8 METHOD_HOLD=6         # no plan: hold the last position

std_msgs/Header header      # stamp: the plant time this sample is for
uint64 step                 # the plant step id this sample is for
string[] name
float64[] position          # [rad]
float64[] velocity          # [rad/s]
float64[] acceleration      # [rad/s^2]
uint8 method
string plan_id
uint32 repetition           # repetition counter of the plan (0-based)
