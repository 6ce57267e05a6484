//! What a calibration drive's protocol knows about the driver's intention: the
//! destinations in the order given and the route through the free world to each
//! (paper section II: the calibration drive follows a predefined sequence of
//! destinations, so afterwards the whole route is known).
//!
//! Labels from the chair's own motion (which plan explains where the chair went)
//! hide every distortion the chair executes: a joystick signal rotated by 20°
//! turns the chair, and the motion then names the turned plan. The route does not
//! depend on the signal: [`RouteLabeller::label`] names the plan that best follows
//! the route from where the chair is, with the free time it has, which is what a
//! driver who follows the protocol means to do. It is a route follower of its own,
//! with its own fixed weights, and knows nothing of a driver model's choices.

use crate::geometry::Pose2;
use crate::paths::PathSet;

use super::chair::wrap;
use super::navigation::NavigationField;
use super::scenario::{Direction, Goal};
use super::world::World;

/// How far ahead a plan's progress along the route is judged [s].
pub const ROUTE_LOOK: f64 = 1.5;
/// Metres of route a radian of heading off the route costs [m/rad].
pub const ROUTE_HEADING: f64 = 0.3;
/// A plan free for less than this is cut short [s]; each second short costs
/// [`ROUTE_SHORT`] metres of route.
pub const ROUTE_SAFE: f64 = 1.0;
/// Metres of route a second of free time short of [`ROUTE_SAFE`] costs [m/s].
pub const ROUTE_SHORT: f64 = 2.0;
/// Within this of a destination [m] the wanted heading turns to the destination's.
const NEAR: f64 = 2.0;
/// Within this of a backward destination [m] the way is driven backwards.
const BACKWARD_NEAR: f64 = 3.5;

/// The route of a calibration drive: each destination's way through the world.
#[derive(Debug, Clone)]
pub struct RouteLabeller {
    goals: Vec<Goal>,
    fields: Vec<NavigationField>,
    /// Each path's pose after [`ROUTE_LOOK`] from the origin.
    ahead: Vec<Pose2>,
}

impl RouteLabeller {
    /// The route to each of `goals` in `world`, on a navigation grid of `resolution`
    /// [m] keeping `clearance` [m] from obstacles (the episode's `nav_resolution` and
    /// `nav_clearance`), for the plans of `paths`.
    pub fn new(
        world: &World,
        goals: &[Goal],
        paths: &PathSet,
        resolution: f64,
        clearance: f64,
    ) -> Result<Self, crate::grid::GridError> {
        let fields = goals
            .iter()
            .map(|g| NavigationField::new(world, [g.pose.x, g.pose.y], resolution, clearance))
            .collect::<Result<Vec<_>, _>>()?;
        let ahead = paths
            .paths()
            .iter()
            .map(|p| Pose2::after_arc(p.v, p.omega, ROUTE_LOOK))
            .collect();
        Ok(Self {
            goals: goals.to_vec(),
            fields,
            ahead,
        })
    }

    /// The number of destinations.
    pub fn goals(&self) -> usize {
        self.goals.len()
    }

    /// The plan (index into the path set given to [`RouteLabeller::new`]) that best
    /// follows the route to destination `goal` from `pose` [m, m, rad], when each
    /// plan is free for `free_time` [s]: the best of [`RouteLabeller::scores`];
    /// `None` where it scores none.
    pub fn label(
        &self,
        goal: usize,
        pose: Pose2,
        paths: &PathSet,
        free_time: &[f32],
    ) -> Option<usize> {
        let mut s = vec![f64::NEG_INFINITY; paths.len()];
        if !self.scores(goal, pose, paths, free_time, &mut s) {
            return None;
        }
        let mut best: Option<(f64, usize)> = None;
        for (k, &v) in s.iter().enumerate() {
            if v > f64::NEG_INFINITY && best.is_none_or(|(b, _)| v > b) {
                best = Some((v, k));
            }
        }
        best.map(|(_, k)| k)
    }

    /// How well each plan follows the route to destination `goal` from `pose` [m, m,
    /// rad] when each is free for `free_time` [s], into `out` [m of route]: the metres
    /// of route gained over [`ROUTE_LOOK`] (or up to where the plan is blocked), less
    /// [`ROUTE_HEADING`] per radian that its end heads off the route (the
    /// destination's heading when near it) and [`ROUTE_SHORT`] per second it is free
    /// short of [`ROUTE_SAFE`]. Forward plans only, except within 3.5 m of a
    /// destination to be reached backwards; plans blocked at once score −∞. Stopped
    /// at the destination (within half its tolerance), the less motion the better.
    /// False (and `out` all −∞) when `goal` is past the last destination or the
    /// lengths do not match.
    pub fn scores(
        &self,
        goal: usize,
        pose: Pose2,
        paths: &PathSet,
        free_time: &[f32],
        out: &mut [f64],
    ) -> bool {
        out.fill(f64::NEG_INFINITY);
        let (Some(g), Some(field)) = (self.goals.get(goal), self.fields.get(goal)) else {
            return false;
        };
        let n = paths.len();
        if free_time.len() != n || self.ahead.len() != n || out.len() != n {
            return false;
        }
        let d_goal = (g.pose.x - pose.x).hypot(g.pose.y - pose.y);
        let backward = g.direction == Direction::Backward && d_goal < BACKWARD_NEAR;
        let near = (1.0 - d_goal / NEAR).clamp(0.0, 1.0);
        let arrived = d_goal < g.tolerance[0] * 0.5
            && (g.tolerance[1] >= std::f64::consts::PI
                || wrap(pose.theta - g.pose.theta).abs() < g.tolerance[1] * 0.5);
        let here = field.cost([pose.x, pose.y]);
        for (k, (p, o)) in paths.paths().iter().zip(out.iter_mut()).enumerate() {
            let tf = free_time[k] as f64;
            // Blocked at once, or NaN (a free time the caller did not know).
            if tf.is_nan() || tf <= 0.0 {
                continue;
            }
            if arrived {
                *o = -(p.v.abs() + 0.3 * p.omega.abs());
                continue;
            }
            if (backward && p.v > 0.0) || (!backward && p.v < 0.0) {
                continue;
            }
            let end = if tf >= ROUTE_LOOK {
                pose.compose(&self.ahead[k])
            } else {
                pose.compose(&Pose2::after_arc(p.v, p.omega, tf))
            };
            let c = field.cost([end.x, end.y]);
            let progress = if c.is_finite() && here.is_finite() {
                here - c
            } else {
                d_goal - (g.pose.x - end.x).hypot(g.pose.y - end.y)
            };
            let way = field.descent([end.x, end.y]).map(|a| {
                if backward {
                    a + std::f64::consts::PI
                } else {
                    a
                }
            });
            let want = match way {
                Some(a) => a + wrap(g.pose.theta - a) * near,
                None => g.pose.theta,
            };
            let heading = if g.tolerance[1] >= std::f64::consts::PI && near > 0.5 {
                0.0
            } else {
                wrap(end.theta - want).abs()
            };
            *o = progress - ROUTE_HEADING * heading - ROUTE_SHORT * (ROUTE_SAFE - tf).max(0.0);
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::Scenario;

    fn corridor() -> (World, Vec<Goal>) {
        let text = "radhar_scenario: 1\nname: c\nworld: {bounds: [-1, -1.5, 9, 1.5]}\n\
                    start: [0, 0, 0]\ngoals: [{pose: [8, 0, 0]}, {pose: [0, 0, 3.14159]}]\n\
                    time_limit: 20\n";
        let s = Scenario::parse(text, "c.yaml".as_ref()).unwrap();
        let w = World::from_scenario(&s, 0.02).unwrap();
        (w, s.goals.clone())
    }

    #[test]
    fn the_route_ahead_names_a_fast_straight_plan_and_a_blocked_one_never() {
        let (w, goals) = corridor();
        let paths = PathSet::paper_200();
        let r = RouteLabeller::new(&w, &goals, &paths, 0.05, 0.3).unwrap();
        let free = vec![4.0f32; paths.len()];
        let k = r
            .label(0, Pose2::new(1.0, 0.0, 0.0), &paths, &free)
            .unwrap();
        let p = paths.paths()[k];
        assert!(p.v > 0.6 && p.omega.abs() < 0.15, "{p:?}");
        // The same plan blocked at once is never the label.
        let mut blocked = free.clone();
        blocked[k] = 0.0;
        assert_ne!(
            r.label(0, Pose2::new(1.0, 0.0, 0.0), &paths, &blocked),
            Some(k)
        );
        // Every plan blocked: no label.
        assert_eq!(
            r.label(
                0,
                Pose2::new(1.0, 0.0, 0.0),
                &paths,
                &vec![0.0; paths.len()]
            ),
            None
        );
    }

    #[test]
    fn heading_off_the_route_the_label_turns_back_toward_it() {
        let (w, goals) = corridor();
        let paths = PathSet::paper_200();
        let r = RouteLabeller::new(&w, &goals, &paths, 0.05, 0.3).unwrap();
        let free = vec![4.0f32; paths.len()];
        // Facing 60° to the left of the way: turn right.
        let k = r
            .label(0, Pose2::new(2.0, 0.0, 1.0), &paths, &free)
            .unwrap();
        assert!(paths.paths()[k].omega < -0.2, "{:?}", paths.paths()[k]);
        // The second destination lies behind: the label turns round, forward.
        let k = r
            .label(1, Pose2::new(6.0, 0.0, 0.0), &paths, &free)
            .unwrap();
        let p = paths.paths()[k];
        assert!(p.v >= 0.0 && p.omega.abs() > 0.2, "{p:?}");
        assert_eq!(r.label(2, Pose2::new(6.0, 0.0, 0.0), &paths, &free), None);
        assert_eq!(r.goals(), 2);
    }
}
