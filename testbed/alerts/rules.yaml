# Legality rule base for alert recommendations (paper Step 4, Stage 3). Data, not code: each rule names the
# recommendation actions it governs, the check (a predicate of testbed/alerts/legality.py) with its
# parameters, and what happens to a violating recommendation: `drop`, or `replace: ACTION` (the replacement is
# checked again and dropped if it violates too). `sources` cites the traffic law the rule stands for.
version: 1
name: generic-motorway
defaults:
  speed_limit_ms: 33.3      # 120 km/h, used when the scenario states no limit
rules:
  - id: no_solid_line_crossing
    text: Do not change lanes across a solid line (or the road edge).
    sources: ["Vienna Convention on Road Traffic Art. 26", "CVC 21460"]
    actions: [change_lane_left, change_lane_right]
    check: line_not_solid
    on_violation: drop
  - id: target_lane_exists
    text: Only recommend moving into a lane that is known to exist.
    sources: ["CVC 21658 (laned roadways)"]
    actions: [change_lane_left, change_lane_right]
    check: target_lane_exists
    on_violation: drop
  - id: speed_limit
    text: Never advise driving faster than the posted speed limit.
    sources: ["CVC 22349", "CVC 22350 (basic speed law)"]
    actions: [accelerate, maintain_speed]
    check: within_speed_limit
    params: {tolerance_ms: 0.0}
    on_violation: {replace: slow_down}
  - id: minimum_following_time
    text: Keep at least a two-second following time to the vehicle ahead.
    sources: ["CVC 21703 (following too closely)", "two-second rule of driver handbooks"]
    actions: [accelerate, maintain_speed]
    check: min_following_time
    params: {min_headway_s: 2.0}
    on_violation: {replace: keep_distance}
  - id: no_stopping_in_travel_lane
    text: Do not stop in a travel lane except to avoid a collision.
    sources: ["CVC 22400 (impeding traffic)", "CVC 21718 (stopping on freeways)"]
    actions: [stop_in_lane]
    check: stop_only_to_avoid_collision
    params: {max_ttc_s: 3.0}
    on_violation: {replace: slow_down}
# Phrases that mean an action in free text (an llm backend's message): a message that mentions an action is
# held to that action's rules even when its structured recommendations leave it out.
action_phrases:
  change_lane_left: ["change lanes to the left", "change to the left lane", "move into the left lane", "move left",
                     "swerve left", "steer left", "overtake on the left", "cross the line to the left"]
  change_lane_right: ["change lanes to the right", "change to the right lane", "move into the right lane",
                      "move right", "swerve right", "steer right", "overtake on the right",
                      "cross the line to the right"]
  accelerate: ["speed up", "accelerate", "go faster", "increase your speed", "increase speed"]
  stop_in_lane: ["stop in the lane", "stop in your lane", "come to a full stop in the lane"]
