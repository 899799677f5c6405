//! Lowering gridworlds (semantics.md §4). The MDP state is the robot's cell and each
//! drone's route index and heading; only states reachable from the start are built.
//! `obs(s, a, s')` depends on `s'` only: every static sensor's reading and every drone's
//! position and camera reading, interned as one observation symbol. Observers that are
//! not a clock (semantics.md §3b) erase some moves: `changes` those after which that
//! symbol is the one before, `events` those after which no sensor or camera detects the
//! robot.

use super::{Mdp, MdpBuilder, SILENT};
use crate::check::grid::{ALARM, Drone, GridSpec};
use crate::syntax::ast::{Direction, Observer, SensorKind};
use std::collections::HashMap;
use std::collections::VecDeque;

/// Robot actions, in this order: `N S E W`.
pub const ACTIONS: [&str; 4] = ["N", "S", "E", "W"];

/// A drone's state: its index on the route and whether it heads towards the route's end.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct DroneAt {
    index: u32,
    forward: bool,
}

impl DroneAt {
    fn code(self) -> u32 {
        self.index * 2 + u32::from(self.forward)
    }
    fn decode(code: u32) -> DroneAt {
        DroneAt { index: code / 2, forward: code % 2 == 1 }
    }
}

/// The drone's next states with their probabilities: it advances along its route with
/// its move probability, turning around on arriving at either end.
fn drone_moves(d: &Drone, at: DroneAt) -> Vec<(DroneAt, f64)> {
    let len = d.route.len() as u32;
    if len <= 1 || d.move_prob == 0.0 {
        return vec![(at, 1.0)];
    }
    let index = if at.forward { at.index + 1 } else { at.index - 1 };
    let forward = if index == len - 1 {
        false
    } else if index == 0 {
        true
    } else {
        at.forward
    };
    let moved = DroneAt { index, forward };
    if d.move_prob == 1.0 { vec![(moved, 1.0)] } else { vec![(moved, d.move_prob), (at, 1.0 - d.move_prob)] }
}

struct Geo<'a> {
    g: &'a GridSpec,
}

impl Geo<'_> {
    /// The neighbour of `c` in direction `d`, if it is inside the grid.
    fn step(&self, c: u32, d: Direction) -> Option<u32> {
        let (w, h) = (self.g.width, self.g.height);
        let (r, col) = (c / w, c % w);
        match d {
            Direction::North if r > 0 => Some(c - w),
            Direction::South if r + 1 < h => Some(c + w),
            Direction::East if col + 1 < w => Some(c + 1),
            Direction::West if col > 0 => Some(c - 1),
            _ => None,
        }
    }
    /// Where the robot lands moving `d` from `c`: walls and the border bounce it back.
    fn land(&self, c: u32, d: Direction) -> u32 {
        match self.step(c, d) {
            Some(t) if !self.g.wall[t as usize] => t,
            _ => c,
        }
    }
    /// The robot's outcomes for action `d`: intended with `slip`, each perpendicular
    /// direction with `(1 - slip) / 2`; outcomes landing on the same cell add up.
    fn robot_moves(&self, c: u32, d: Direction) -> Vec<(u32, f64)> {
        let p = self.g.slip;
        let side = (1.0 - p) / 2.0;
        let (l, r) = match d {
            Direction::North | Direction::South => (Direction::West, Direction::East),
            Direction::East | Direction::West => (Direction::North, Direction::South),
        };
        let mut out: Vec<(u32, f64)> = Vec::with_capacity(3);
        for (dir, q) in [(d, p), (l, side), (r, side)] {
            if q <= 0.0 {
                continue;
            }
            let t = self.land(c, dir);
            match out.iter_mut().find(|(x, _)| *x == t) {
                Some(e) => e.1 += q,
                None => out.push((t, q)),
            }
        }
        out.sort_by_key(|x| x.0);
        out
    }
}

fn cell_name(g: &GridSpec, c: u32) -> String {
    let (r, col) = g.row_col(c);
    format!("{c}({r},{col})")
}

pub(super) fn lower(g: &GridSpec, observer: Observer) -> Mdp {
    let geo = Geo { g };
    let n_drones = g.drones.len();
    let dirs = [Direction::North, Direction::South, Direction::East, Direction::West];

    // Propositions: regions, then `alarm`.
    let mut aps: Vec<String> = g.regions.iter().map(|(r, _)| r.clone()).collect();
    aps.push(ALARM.to_string());
    let alarm_ap = (aps.len() - 1) as u32;
    let mut cell_aps: Vec<Vec<u32>> = vec![Vec::new(); g.cells() as usize];
    for (i, (_, cells)) in g.regions.iter().enumerate() {
        for &c in cells {
            cell_aps[c as usize].push(i as u32);
        }
    }
    for c in 0..g.cells() as usize {
        if g.alarm[c] {
            cell_aps[c].push(alarm_ap);
        }
    }

    // Camera coverage of each drone at each route index.
    let cover: Vec<Vec<Vec<u32>>> = g
        .drones
        .iter()
        .map(|d| {
            d.route
                .iter()
                .map(|&c| {
                    let mut v = vec![c];
                    v.extend(d.camera.iter().filter_map(|&dir| geo.step(c, dir)));
                    v.sort_unstable();
                    v.dedup();
                    v
                })
                .collect()
        })
        .collect();

    // State keys: [robot cell, drone codes...].
    let mut index: HashMap<Vec<u32>, u32> = HashMap::new();
    let mut keys: Vec<Vec<u32>> = Vec::new();
    let mut queue = VecDeque::new();
    let mut intern = |key: Vec<u32>, keys: &mut Vec<Vec<u32>>, queue: &mut VecDeque<u32>| -> u32 {
        *index.entry(key.clone()).or_insert_with(|| {
            keys.push(key);
            let id = (keys.len() - 1) as u32;
            queue.push_back(id);
            id
        })
    };
    let drones0: Vec<u32> = g.drones.iter().map(|_| DroneAt { index: 0, forward: true }.code()).collect();
    let mut initial = Vec::new();
    for &(c, p) in &g.start {
        if p > 0.0 {
            let mut key = vec![c];
            key.extend(&drones0);
            initial.push((intern(key, &mut keys, &mut queue), p));
        }
    }

    // Observation symbols, interned, each with whether some sensor or camera detects
    // the robot in it.
    let mut symbols = Symbols::default();
    // The true readings after entering the state `key`.
    let reading = |key: &[u32]| -> Vec<u32> {
        let robot = key[0];
        let mut sym = Vec::with_capacity(g.sensors.len() + 2 * n_drones);
        for s in &g.sensors {
            let seen = s.cover.binary_search(&robot).is_ok();
            sym.push(match (s.kind, seen) {
                (SensorKind::Binary, b) => u32::from(b),
                (SensorKind::Precise, true) => robot + 1,
                (SensorKind::Precise, false) => 0,
            });
        }
        for (k, d) in g.drones.iter().enumerate() {
            let at = DroneAt::decode(key[1 + k]);
            sym.push(d.route[at.index as usize]);
            let seen = cover[k][at.index as usize].binary_search(&robot).is_ok();
            sym.push(if seen { robot + 1 } else { 0 });
        }
        sym
    };
    let noisy = g.is_noisy();
    let mut drawn: Vec<(Vec<u32>, f64)> = Vec::new();

    let mut b = MdpBuilder::new(ACTIONS.iter().map(|s| s.to_string()).collect(), aps);
    let mut next_id = 0u32;
    while let Some(id) = queue.pop_front() {
        debug_assert_eq!(id, next_id);
        next_id += 1;
        let key = keys[id as usize].clone();
        // Under `changes`, a move emits nothing when it leaves the observation as it was.
        let before = if observer == Observer::Changes { symbols.intern(g, reading(&key)).0 } else { u32::MAX };
        let robot = key[0];
        let drones: Vec<DroneAt> = key[1..].iter().map(|&c| DroneAt::decode(c)).collect();
        // Alarm cells disable the robot: only `stop` remains (semantics.md §4).
        if !g.alarm[robot as usize] {
            // The drones' joint moves, independent of the robot.
            let mut joint: Vec<(Vec<u32>, f64)> = vec![(Vec::new(), 1.0)];
            for (k, d) in g.drones.iter().enumerate() {
                let moves = drone_moves(d, drones[k]);
                joint = joint
                    .into_iter()
                    .flat_map(|(v, p)| {
                        moves.iter().map(move |&(m, q)| {
                            let mut v = v.clone();
                            v.push(m.code());
                            (v, p * q)
                        })
                    })
                    .collect();
            }
            for (a, &dir) in dirs.iter().enumerate() {
                let mut succ: Vec<(u32, f64, u32)> = Vec::new();
                for (t, p) in geo.robot_moves(robot, dir) {
                    for (dv, q) in &joint {
                        let mut k2 = vec![t];
                        k2.extend(dv);
                        let sym = reading(&k2);
                        let sid = intern(k2, &mut keys, &mut queue);
                        let emit = |(o, detected): (u32, bool)| match observer {
                            Observer::Changes if o == before => SILENT,
                            Observer::Events if !detected => SILENT,
                            Observer::Clock | Observer::Changes | Observer::Events => o,
                        };
                        if !noisy {
                            succ.push((sid, p * q, emit(symbols.intern(g, sym))));
                            continue;
                        }
                        // One entry per symbol the noisy sensors may draw (semantics.md
                        // §3c); two draws that both emit nothing add up.
                        draws(g, &sym, &mut drawn);
                        for (sym, e) in drawn.drain(..) {
                            let o = emit(symbols.intern(g, sym));
                            match succ.iter_mut().find(|x| x.0 == sid && x.2 == o) {
                                Some(x) => x.1 += p * q * e,
                                None => succ.push((sid, p * q * e, o)),
                            }
                        }
                    }
                }
                b.row(a as u32, succ);
            }
        }
        let mut name = cell_name(g, robot);
        for (k, d) in g.drones.iter().enumerate() {
            let at = drones[k];
            let here = d.route[at.index as usize];
            if d.route.len() > 1 {
                let towards = if at.forward { at.index + 1 } else { at.index - 1 };
                name.push_str(&format!(" {}@{}>{}", d.name, here, d.route[towards as usize]));
            } else {
                name.push_str(&format!(" {}@{}", d.name, here));
            }
        }
        b.end_state(name, cell_aps[robot as usize].iter().copied());
    }
    b.finish(initial, symbols.names)
}

/// The interned observation symbols: a tuple of readings (sensors, then each drone's
/// position and camera reading) to a dense id, its display name and whether it detects
/// the robot (a binary sensor `on`, a precise sensor or a camera reading a cell).
#[derive(Default)]
struct Symbols {
    index: HashMap<Vec<u32>, u32>,
    names: Vec<String>,
    detects: Vec<bool>,
}

impl Symbols {
    fn intern(&mut self, g: &GridSpec, sym: Vec<u32>) -> (u32, bool) {
        if let Some(&id) = self.index.get(&sym) {
            return (id, self.detects[id as usize]);
        }
        let ns = g.sensors.len();
        let mut detected = sym[..ns].iter().any(|&v| v != 0);
        let mut parts = Vec::new();
        for (s, &v) in g.sensors.iter().zip(&sym) {
            parts.push(match s.kind {
                SensorKind::Binary => format!("{}:{}", s.name, if v == 1 { "on" } else { "off" }),
                SensorKind::Precise if v == 0 => format!("{}:-", s.name),
                SensorKind::Precise => format!("{}:{}", s.name, v - 1),
            });
        }
        for (k, d) in g.drones.iter().enumerate() {
            let (pos, seen) = (sym[ns + 2 * k], sym[ns + 2 * k + 1]);
            detected |= seen != 0;
            parts.push(if seen == 0 {
                format!("{}@{}:-", d.name, pos)
            } else {
                format!("{}@{}:{}", d.name, pos, seen - 1)
            });
        }
        let id = self.names.len() as u32;
        self.names.push(if parts.is_empty() { "-".into() } else { parts.join(" ") });
        self.detects.push(detected);
        self.index.insert(sym, id);
        (id, detected)
    }
}

/// `E(· | s')` of semantics.md §3c: the symbols the noisy sensors and cameras may draw
/// when the true readings are `truth`, with their probabilities (readings independent),
/// the true symbol first when it is possible. Zero-probability draws are left out.
fn draws(g: &GridSpec, truth: &[u32], out: &mut Vec<(Vec<u32>, f64)>) {
    out.clear();
    out.push((Vec::with_capacity(truth.len()), 1.0));
    let ns = g.sensors.len();
    for (i, &v) in truth.iter().enumerate() {
        // The reading's alternatives: the true one, then the noisy one.
        let (miss, false_alarm) = if i < ns {
            (g.sensors[i].miss, g.sensors[i].false_alarm)
        } else if (i - ns) % 2 == 1 {
            (g.drones[(i - ns) / 2].miss, 0.0)
        } else {
            (0.0, 0.0) // a drone's position is never noisy
        };
        let alt: [(u32, f64); 2] =
            if v != 0 { [(v, 1.0 - miss), (0, miss)] } else { [(0, 1.0 - false_alarm), (1, false_alarm)] };
        let n = out.len();
        if alt[1].1 > 0.0 {
            for j in 0..n {
                let mut sym = out[j].0.clone();
                sym.push(alt[1].0);
                out.push((sym, out[j].1 * alt[1].1));
            }
        }
        for e in &mut out[..n] {
            e.0.push(alt[0].0);
            e.1 *= alt[0].1;
        }
        out.retain(|e| e.1 > 0.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::grid::Sensor;

    fn grid() -> GridSpec {
        // 3 x 3, wall at 4 (the centre), alarm at 8.
        let mut wall = vec![false; 9];
        wall[4] = true;
        let mut alarm = vec![false; 9];
        alarm[8] = true;
        GridSpec {
            width: 3,
            height: 3,
            wall,
            alarm,
            slip: 0.6,
            start: vec![(0, 1.0)],
            regions: vec![],
            sensors: vec![Sensor {
                name: "s".into(),
                kind: SensorKind::Binary,
                cover: vec![1],
                miss: 0.0,
                false_alarm: 0.0,
            }],
            drones: vec![],
        }
    }

    #[test]
    fn corner_and_wall_rows() {
        let g = grid();
        let geo = Geo { g: &g };
        // From the corner 0, N bounces: 0.6 + 0.2 (W bounces) stay, 0.2 east.
        assert_eq!(geo.robot_moves(0, Direction::North), vec![(0, 0.8), (1, 0.2)]);
        // From 1, S hits the wall at 4: stays with 0.6, slips to 0 and 2.
        let m = geo.robot_moves(1, Direction::South);
        assert_eq!(m.len(), 3);
        assert!((m.iter().find(|x| x.0 == 1).unwrap().1 - 0.6).abs() < 1e-12);
        for c in 0..9 {
            for d in [Direction::North, Direction::South, Direction::East, Direction::West] {
                let s: f64 = geo.robot_moves(c, d).iter().map(|x| x.1).sum();
                assert!((s - 1.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn drone_turns_around_at_both_ends() {
        let d = Drone { name: "d".into(), route: vec![34, 28, 22], move_prob: 0.65, camera: vec![], miss: 0.0 };
        let start = DroneAt { index: 0, forward: true };
        let m = drone_moves(&d, start);
        assert_eq!(m.len(), 2);
        assert_eq!((m[0].0, m[1].0), (DroneAt { index: 1, forward: true }, start));
        assert!((m[0].1 - 0.65).abs() < 1e-15 && (m[1].1 - 0.35).abs() < 1e-15);
        // Arriving at the far end flips the heading.
        let m = drone_moves(&d, DroneAt { index: 1, forward: true });
        assert_eq!(m[0].0, DroneAt { index: 2, forward: false });
        let m = drone_moves(&d, DroneAt { index: 1, forward: false });
        assert_eq!(m[0].0, DroneAt { index: 0, forward: true });
        let one = Drone { route: vec![5], ..d };
        assert_eq!(drone_moves(&one, start), vec![(start, 1.0)]);
    }

    #[test]
    fn alarm_cells_only_stop_and_rows_sum_to_one() {
        let mut g = grid();
        g.start = vec![(7, 1.0)];
        let m = lower(&g, Observer::Clock);
        let alarm = m.state_names.iter().position(|n| n.starts_with("8(")).expect("8 reachable");
        assert!(m.rows(alarm as u32).is_empty());
        for r in 0..m.row_action.len() {
            let s: f64 = m.succs(r).map(|i| m.succ_prob[i]).sum();
            assert!((s - 1.0).abs() < 1e-12);
        }
        // The wall is never a state.
        assert!(!m.state_names.iter().any(|n| n.starts_with("4(")));
    }
}
