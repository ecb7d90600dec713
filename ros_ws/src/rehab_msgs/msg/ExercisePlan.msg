# Exercise plan, hmi -> interpolator (transient local).
std_msgs/Header header
string plan_id
string exercise
string method               # lspb, linear, pulse_linear, cubic, quintic, dynamic, circle
string[] joint_names
trajectory_msgs/JointTrajectoryPoint[] waypoints   # via points; time_from_start may be zero when speed is set
float64 speed               # joint speed for segments without durations [rad/s], 0 = use times
float64 blend_time          # LSPB blend time [s], 0 = default
uint32 repetitions
float64[] rom_min           # range of motion the plan must stay in [rad]
float64[] rom_max
float64 load_kg             # isometric / isotonic load [kg]
string[] parameter_names
float64[] parameter_values
