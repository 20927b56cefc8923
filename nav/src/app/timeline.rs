//! Each scanner's timestamps as one continuous timeline across reconnections.
//!
//! A scanner that re-enumerates on USB has been power-cycled: its millisecond timer restarts
//! from zero. The timeline then continues from the last scan before the outage plus the outage's
//! length measured on the autopilot's boot clock (which did not restart), so estimation and
//! control never see time run backwards. Everything here is computed from message content, so a
//! replay of the same bytes gives the same times.

pub struct Timeline {
    name: &'static str,
    epoch: u32,
    offset: f64,
    /// Time of the last scan and the autopilot boot time then.
    last: Option<(f64, Option<f64>)>,
    period: f64,
}

impl Timeline {
    pub fn new(name: &'static str, period: f64) -> Timeline {
        Timeline {
            name,
            epoch: 0,
            offset: 0.0,
            last: None,
            period,
        }
    }

    /// The timeline time of a scan with device time `raw` from connection `epoch`, or `None`
    /// when it does not advance the timeline (a repeated or reordered scan).
    pub fn map(&mut self, raw: f64, epoch: u32, boot_now: Option<f64>) -> Option<f64> {
        if epoch != self.epoch {
            self.epoch = epoch;
            if let Some((t_last, boot_last)) = self.last {
                let gap = match (boot_now, boot_last) {
                    (Some(n), Some(l)) if n > l => n - l,
                    _ => self.period,
                };
                let expected = t_last + gap.max(self.period);
                self.offset = expected - raw;
                note!(
                    "{}: reconnected; its clock reads {raw:.3} s, the timeline continues at {expected:.3} s",
                    self.name
                );
            }
        }
        let t = raw + self.offset;
        if self.last.is_some_and(|(last, _)| t <= last) {
            return None;
        }
        self.last = Some((t, boot_now));
        Some(t)
    }
}

#[cfg(test)]
mod tests {
    use super::Timeline;

    #[test]
    fn restart_continues_after_the_outage() {
        let mut tl = Timeline::new("lidar-h", 0.025);
        assert_eq!(tl.map(10.0, 1, Some(100.0)), Some(10.0));
        assert_eq!(tl.map(10.025, 1, Some(100.025)), Some(10.025));
        // Replugged: the device clock restarted at 1.5 s, 2 s later on the autopilot's clock.
        let t = tl.map(1.5, 2, Some(102.025)).unwrap();
        assert!((t - 12.025).abs() < 1e-9);
        let t = tl.map(1.525, 2, Some(102.05)).unwrap();
        assert!((t - 12.05).abs() < 1e-9);
        // A repeated scan does not advance time.
        assert_eq!(tl.map(1.525, 2, Some(102.05)), None);
    }

    #[test]
    fn without_autopilot_clock_one_period_passes() {
        let mut tl = Timeline::new("lidar-v", 0.1);
        tl.map(5.0, 1, None);
        let t = tl.map(0.2, 2, None).unwrap();
        assert!((t - 5.1).abs() < 1e-9);
    }
}
