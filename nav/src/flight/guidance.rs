//! What the sequencer flies with: the controller and reference behind one trait, so the
//! machine is tested with a trivial guidance and the method's modules stay out of it.

use crate::control::{Command, RefPoint, Rpt};
use crate::reference::{Reference, Waypoint};

/// The controller and the reference the machine flies with.
pub trait Guidance {
    /// One control step.
    fn control(&mut self, dt: f64, r: &RefPoint, p: [f64; 3], v: [f64; 3]) -> Command;
    /// Clear integrators.
    fn reset(&mut self);
    /// Plan the waypoint reference from rest at `start`.
    fn plan(&mut self, start: [f64; 3], start_yaw: f64, waypoints: &[Waypoint]);
    /// The planned reference `t` seconds after its start.
    fn reference(&self, t: f64) -> RefPoint;
    /// Duration of the plan including holds.
    fn duration(&self) -> f64;
}

/// The method's RPT controller and reference generator.
pub struct MethodGuidance {
    rpt: Rpt,
    reference: Option<Reference>,
    a_max: f64,
}

impl MethodGuidance {
    pub fn new(rpt: Rpt, a_max: f64) -> Self {
        MethodGuidance {
            rpt,
            reference: None,
            a_max,
        }
    }
}

impl Guidance for MethodGuidance {
    fn control(&mut self, dt: f64, r: &RefPoint, p: [f64; 3], v: [f64; 3]) -> Command {
        self.rpt.update(dt, r, p, v)
    }
    fn reset(&mut self) {
        self.rpt.reset()
    }
    fn plan(&mut self, start: [f64; 3], start_yaw: f64, waypoints: &[Waypoint]) {
        self.reference = Some(Reference::new(start, start_yaw, waypoints, self.a_max));
    }
    fn reference(&self, t: f64) -> RefPoint {
        match &self.reference {
            Some(r) => r.at(t),
            None => RefPoint::default(),
        }
    }
    fn duration(&self) -> f64 {
        self.reference.as_ref().map_or(0.0, Reference::duration)
    }
}
