"""pan2013's evaluation of the physical state of the training impaired limb
(PSTIL): sliding features of the tracking errors (eq. 1), the fuzzy inputs
(eq. 2), Mamdani inference over Table 1 and the disturbance level. No rclpy."""
