# Human-robot interaction estimated by the controller (zhang2011 eqs. 6-7).
uint8 MODE_NONE=0
uint8 MODE_ASSIST=1
uint8 MODE_RESIST=2

std_msgs/Header header
uint64 step
string[] name
float64[] voluntary_torque  # estimated voluntary joint torque [N m]
float64[] robot_torque      # torque the robot supplies [N m]
geometry_msgs/Vector3 voluntary_force   # force the patient adds at the sensor [N]
float64 static_force        # Fs, what the limb's weight presses with (eq. 6) [N]
float64 measured_force      # sensed pressing force F [N]
uint8 mode
