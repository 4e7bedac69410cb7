// Measure-Mul on a Spot with an arm, in the reference's "debug" map (the square [0, 8]²).
// Every controller's targets come from the simulator's prediction for the action: a move's
// body pose, a view's hand pose. See docs/robot.md.
robot spot for measure_mul

observe { body: robot.body, hand: robot.hand }

safety {
  regions: [MAP],
  margin: FOOTPRINT,
  speed: 0.5,
  turn: 0.8,
  hand_speed: 0.3,
  timeout: 30s,
}

skills {
  Calibrate(r, t)            => capture(r, t)
  HandViewObject(r, t)       => move_hand(r)
  Measure(r, t)              => capture(r, t)
  MoveAwayFromObject(r, t)   => navigate(r)
  MoveToHandViewObject(r, t) => navigate(r)
}
