// Climb-Measure on a Spot with an arm, in the reference's `sqh_final` map (two convex hulls).
// Every controller's targets come from the simulator's prediction for the action: a move's
// body pose, a view's hand pose, where a placed stair lands. See docs/robot.md.
robot spot for climb_measure

observe { body: robot.body, hand: robot.hand, gripper: robot.gripper_open, held: held }

safety {
  regions: [HULL_A, HULL_B],
  reach: spot_reachable,
  speed: 0.5,
  turn: 0.8,
  hand_speed: 0.3,
  timeout: 30s,
}

skills {
  Calibrate(r, t)                       => capture(r, t)
  HandViewObject(r, t)                  => move_hand(r)
  Measure(r, t)                         => capture(r, t)
  MoveAwayFromObject(r, t)              => navigate(r), stow(r)
  MoveAwayFromObjectStair(r, s, t)      => navigate(r), stow(r)
  MoveToHandViewObject(r, t)            => navigate(r)
  MoveToOnStairsHandViewObject(r, s, t) => navigate(r), stow(r)
  MoveToPlaceObject(r, s, t)            => navigate(r)
  MoveToReachObject(r, s)               => navigate(r)
  PickObjectFromTop(r, s)               => move_hand(r), grasp(r, s)
  PlaceObjectInFront(r, s, t)           => release(r, s), stow(r)
}
