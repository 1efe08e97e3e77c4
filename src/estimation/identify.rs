//! Identification through the loop: the excitation plays whatever board the loop drives — its
//! commands go out through Actuate, the ball comes back through Sense (and Perceive) — and the
//! ticks are logged as a recording holds them, for `identified_model`. Each measurement is
//! logged at the tick its stamp gives; the rest of its latency is identified, not assumed.

use bevy::prelude::*;

use super::excitation::{Excitation, ExcitationSignal};
use super::sysid::{AxisLog, SysidLog};
use crate::control::ChooseControl;
use crate::level::Level;
use crate::schedule::{LoopSystems, LoopTick};
use crate::signals::{Actor, BallMeasurement, ControlSignal};

/// Ticks without a measurement after which the ball counts as taken off the board (to be put
/// back): the excitation's hold forgets where it was (half a second at 50 Hz).
const TAKEN_OFF_TICKS: usize = 25;

/// The excitation's commands from the measurements, and the log they make.
#[derive(Debug, Clone)]
pub struct ExcitationLog {
    signal: ExcitationSignal,
    log: SysidLog,
    unseen: usize,
}

impl ExcitationLog {
    /// The excitation of `excitation.seed` on `level`'s plate at `excitation.loop_hz`.
    pub fn new(level: &Level, excitation: &Excitation) -> ExcitationLog {
        let signal = ExcitationSignal::new(level, excitation.seed, excitation.loop_hz);
        ExcitationLog {
            log: SysidLog {
                period_s: signal.period_s(),
                stamped_lag_ticks: 0,
                outer: AxisLog::default(),
                inner: AxisLog::default(),
            },
            signal,
            unseen: 0,
        }
    }

    /// This tick's command, given its measurement `z` and that measurement's lag in ticks as
    /// its stamp gives it: the log holds the measurement at the tick it shows.
    pub fn tick(&mut self, z: Option<[f64; 2]>, lag: u64) -> [f64; 2] {
        let k = self.log.outer.u.len();
        let u = self.signal.command(k, z);
        self.log.outer.u.push(u[0]);
        self.log.inner.u.push(u[1]);
        self.log.outer.y.push(None);
        self.log.inner.y.push(None);
        match z {
            Some(p) => {
                if let Some(at) = k.checked_sub(lag as usize) {
                    self.log.outer.y[at] = Some(p[0]);
                    self.log.inner.y[at] = Some(p[1]);
                }
                self.unseen = 0;
            }
            None => {
                self.unseen += 1;
                if self.unseen == TAKEN_OFF_TICKS {
                    self.signal.restart();
                }
            }
        }
        u
    }

    /// Ticks logged.
    pub fn ticks(&self) -> usize {
        self.log.outer.u.len()
    }

    /// The log, each measurement at the tick its stamp gives (so its stamped lag is 0).
    pub fn log(&self) -> SysidLog {
        self.log.clone()
    }
}

/// The excitation playing the loop's board, its log so far, how many ticks it plays, and where
/// the log goes when they have played.
#[derive(Resource, Debug, Clone)]
pub struct Exciting {
    pub log: ExcitationLog,
    pub ticks: usize,
    pub out: SharedLog,
}

/// The excitation's log once it has played (then the app is asked to exit).
pub type SharedLog = std::sync::Arc<std::sync::Mutex<Option<SysidLog>>>;

/// The excitation's command: after the controllers' choice, before a real board's safety.
#[derive(SystemSet, Debug, Clone, PartialEq, Eq, Hash)]
pub struct Excite;

/// Plays the excitation in the Control stage's place for `ticks` (add it to an app of the
/// loop); then the board is held level, the log is in `out` and the app is asked to exit.
pub struct ExcitePlugin {
    pub log: ExcitationLog,
    pub ticks: usize,
    pub out: SharedLog,
}

impl Plugin for ExcitePlugin {
    fn build(&self, app: &mut App) {
        app.insert_resource(Exciting {
            log: self.log.clone(),
            ticks: self.ticks,
            out: self.out.clone(),
        })
        .init_resource::<ControlSignal>()
        .configure_sets(
            FixedUpdate,
            Excite.in_set(LoopSystems::Control).after(ChooseControl),
        )
        .add_systems(FixedUpdate, excite.in_set(Excite));
    }
}

fn excite(
    tick: Res<LoopTick>,
    measurement: Res<BallMeasurement>,
    mut exciting: ResMut<Exciting>,
    mut signal: ResMut<ControlSignal>,
    mut exit: MessageWriter<AppExit>,
) {
    if exciting.log.ticks() >= exciting.ticks {
        if let Ok(mut out) = exciting.out.lock()
            && out.is_none()
        {
            *out = Some(exciting.log.log());
            exit.write(AppExit::Success);
        }
        *signal = ControlSignal::default();
        return;
    }
    let lag = tick.0.saturating_sub(measurement.tick);
    let u = exciting.log.tick(measurement.position, lag);
    *signal = ControlSignal {
        u,
        actor: Actor::Excitation,
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The log holds a tick per command, and each measurement at the tick its stamp gives.
    #[test]
    fn the_log_keeps_every_tick_and_measures_the_lag() {
        let level = crate::level::find_level("flat-sine").unwrap();
        let excitation = Excitation {
            loop_hz: 50.0,
            seconds: 10.0,
            seed: 3,
        };
        let mut log = ExcitationLog::new(&level, &excitation);
        for k in 0..100 {
            // Every tenth tick nothing; the rest show the ball of two ticks before, stamped so.
            let z = (k % 10 != 0).then_some([k as f64, 0.08]);
            let u = log.tick(z, 2);
            assert!(u.iter().all(|v| v.abs() <= 0.1));
        }
        let l = log.log();
        assert_eq!(log.ticks(), 100);
        assert_eq!(l.outer.u.len(), 100);
        assert_eq!(l.outer.y[5], Some(7.0), "tick 7's measurement shows tick 5");
        assert_eq!(l.outer.y[98..], [None, None], "not yet arrived");
        assert_eq!(l.inner.y.iter().filter(|y| y.is_none()).count(), 11);
        assert_eq!(l.stamped_lag_ticks, 0);
        assert_eq!(l.period_s, 0.02);
    }
}
