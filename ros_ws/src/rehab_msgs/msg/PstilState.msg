# Physical state of the limb (pan2013 PSTIL), evaluator -> interpolator, hmi.
uint8 LEVEL_NONE=0
uint8 LEVEL_SMALL=1
uint8 LEVEL_LARGE=2

std_msgs/Header header
uint64 step
string[] name
float64[] position_feature  # sliding std of the position error (pan2013 eq. 1) [rad]
float64[] velocity_feature  # sliding std of the velocity error [rad/s]
float64[] error_range       # range of the position error over the window [rad]
float64[] chi_p             # fuzzy input, scaled into [-0.1, 1.0]
float64[] chi_v             # fuzzy input, scaled into [-0.2, 1.2]
float64[] rho               # defuzzified output in [0, 1], per joint
float64 rho_max             # max over joints: drives the dynamic interpolator
uint8 level                 # disturbance level from rho_max
