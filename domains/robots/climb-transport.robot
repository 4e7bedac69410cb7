// Climb-Transport on a Spot with an arm, in the reference's `sqh_final` map (two convex hulls).
// Every controller's targets come from the simulator's prediction for the action: a move's
// body pose, a view's hand pose, where a placed stair or a put target lands. See docs/robot.md.
robot spot for climb_transport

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
  Grasp(r, t)                           => grasp(r, t), stow(r)
  HandViewObject(r, t)                  => move_hand(r)
  MoveAwayFromOffStair(r, s)            => navigate(r), stow(r)
  MoveAwayFromOnStair(r, s, t)          => navigate(r), stow(r)
  MoveToHandViewObject(r, t)            => navigate(r)
  MoveToOnStairsHandViewObject(r, s, t) => navigate(r), stow(r)
  MoveToPlaceStair(r, s, t)             => navigate(r), release(r, s), stow(r)
  MoveToReachObject(r, s)               => navigate(r)
  PickObjectFromTop(r, s)               => move_hand(r), grasp(r, s)
  Put(r, a, b)                          => release(r, a)
}
