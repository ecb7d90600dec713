# Safety state of the plant (hardware layer) or the hmi (supervisor).
uint8 STATE_OK=0
uint8 STATE_SAFE_HOLD=1     # gravity-compensated stiff hold at the fault position
uint8 STATE_ESTOP=2         # brakes engaged, motor torque off, latched
uint8 STATE_STOPPED=3       # stopped by the supervisor (see stop_category)
uint8 STATE_FINISHED=4      # session finished normally

std_msgs/Header header
string source               # node that publishes it
uint8 state
string state_name
uint8 stop_category         # IEC 60204-1 stop category 0, 1 or 2 (when stopped)
string reason
bool latched                # needs an explicit reset
uint64 step
uint64 deadline_misses      # realtime: late commands
uint64 late_periods         # realtime: periods that started later than a fifth of the period
uint64 lockstep_timeouts    # lockstep: steps taken with the hold torque after a timeout
uint64 rejected_commands    # every command not applied, of every kind below
uint64 rejected_invalid     # NaN/inf, wrong length, unknown or repeated joint
uint64 rejected_wrong_step  # for another step than the one being answered
uint64 rejected_foreign     # from a publisher that does not hold the command claim
uint64 commander_faults     # the commander died or went silent
string commander            # who holds the command claim ('' = nobody)
uint64 saturations          # steps in which a torque was clamped
string[] saturated_joints
