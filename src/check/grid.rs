//! Checks of gridworld scenarios (semantics.md §4): geometry, sensors, drones, variants.

use super::{Cx, Names, noise_clauses, once};
use crate::diag::{Code, Diagnostic, Span, suggest};
use crate::syntax::ast::*;

/// The largest grid accepted; larger ones are surely a typo and would exhaust memory.
const MAX_CELLS: u64 = 1 << 20;

#[derive(Clone, Debug)]
pub struct Sensor {
    pub name: String,
    pub kind: SensorKind,
    /// Covered cells, sorted.
    pub cover: Vec<u32>,
    /// The probability that the covered robot goes unseen (semantics.md §3c).
    pub miss: f64,
    /// The probability that a binary sensor reads `on` where the robot is not.
    pub false_alarm: f64,
}

impl Sensor {
    pub fn is_noisy(&self) -> bool {
        self.miss > 0.0 || self.false_alarm > 0.0
    }
}

#[derive(Clone, Debug)]
pub struct Drone {
    pub name: String,
    pub route: Vec<u32>,
    pub move_prob: f64,
    pub camera: Vec<Direction>,
    /// The probability that the camera misses the robot it covers (semantics.md §3c).
    pub miss: f64,
}

/// At most this many noisy sensors and cameras: each doubles the number of symbols a move
/// may emit, so a move has at most `2^MAX_NOISY` of them.
pub const MAX_NOISY: usize = 10;

/// A validated gridworld.
#[derive(Clone, Debug)]
pub struct GridSpec {
    pub width: u32,
    pub height: u32,
    pub wall: Vec<bool>,
    pub alarm: Vec<bool>,
    pub slip: f64,
    pub start: Vec<(u32, f64)>,
    /// Region name and its cells (sorted).
    pub regions: Vec<(String, Vec<u32>)>,
    pub sensors: Vec<Sensor>,
    pub drones: Vec<Drone>,
}

impl GridSpec {
    /// Whether some sensor or camera is noisy (semantics.md §3c).
    pub fn is_noisy(&self) -> bool {
        self.sensors.iter().any(Sensor::is_noisy) || self.drones.iter().any(|d| d.miss > 0.0)
    }
}

/// The name of the built-in proposition that holds in alarm cells.
pub const ALARM: &str = "alarm";

impl GridSpec {
    pub(crate) fn propositions(&self) -> Names {
        let mut n = Names::default();
        let mut cx = Cx::default();
        for s in self.regions.iter().map(|(r, _)| r.as_str()).chain([ALARM]) {
            n.declare(&mut cx, &Ident { name: s.to_string(), span: Span::default() }, "proposition");
        }
        n
    }
    pub fn cells(&self) -> u32 {
        self.width * self.height
    }
    pub fn row_col(&self, c: u32) -> (u32, u32) {
        (c / self.width, c % self.width)
    }
}

pub(super) fn variant_names(s: &Scenario) -> Vec<String> {
    s.decls
        .iter()
        .filter_map(|d| match &d.kind {
            DeclKind::Variant { name, .. } => Some(name.name.clone()),
            _ => None,
        })
        .collect()
}

/// The name a declaration defines, for variants that replace it.
fn decl_key(k: &DeclKind) -> Option<(u8, &str)> {
    match k {
        DeclKind::Region { name, .. } => Some((0, &name.name)),
        DeclKind::Sensor { name, .. } | DeclKind::Drone { name, .. } => Some((1, &name.name)),
        DeclKind::Candidate { decl, .. } => decl_key(&decl.kind),
        _ => None,
    }
}

fn singleton_key(k: &DeclKind) -> Option<u8> {
    Some(match k {
        DeclKind::Grid { .. } => 0,
        DeclKind::Walls(_) => 1,
        DeclKind::Alarms(_) => 2,
        DeclKind::Slip(_) => 3,
        DeclKind::Start(_) => 4,
        DeclKind::Task(_) => 5,
        DeclKind::Secret(_) => 6,
        DeclKind::Objective(_) => 7,
        DeclKind::Thresholds(_) => 8,
        DeclKind::Observer(_) => 9,
        DeclKind::Budget(_) => 10,
        _ => return None,
    })
}

/// The base declarations with the named variant applied: `without` removes regions,
/// sensors and drones; a declaration replaces the one of the same name (or kind, for
/// singletons such as `slip` or `task`) or adds a new one.
pub(super) fn apply_variant(s: &Scenario, variant: Option<&str>, cx: &mut Cx) -> Option<Vec<Decl>> {
    let mut decls: Vec<Decl> =
        s.decls.iter().filter(|d| !matches!(d.kind, DeclKind::Variant { .. })).cloned().collect();
    let mut seen: Vec<&Ident> = Vec::new();
    for d in &s.decls {
        if let DeclKind::Variant { name, .. } = &d.kind {
            if let Some(first) = seen.iter().find(|i| i.name == name.name) {
                cx.push(
                    Diagnostic::error(Code::DuplicateName, format!("variant `{}` is declared twice", name.name))
                        .at(name.span, "declared again here")
                        .also(first.span, "first declared here")
                        .help("give each variant a distinct name"),
                );
            }
            seen.push(name);
            for item in match &d.kind {
                DeclKind::Variant { items, .. } => items,
                _ => unreachable!(),
            } {
                if let VariantItem::Decl(inner) = item
                    && matches!(inner.kind, DeclKind::Variant { .. } | DeclKind::Grid { .. })
                {
                    cx.push(
                            Diagnostic::error(Code::Variant, "a variant cannot declare a grid or another variant")
                                .at(inner.keyword, "not allowed in a variant")
                                .help("a variant changes the sensors, drones, regions, walls, alarms, slip, start, observer, formulas or thresholds of the base scenario"),
                        );
                }
            }
        }
    }
    let Some(vname) = variant else {
        return Some(decls);
    };
    let Some(items) = s.decls.iter().find_map(|d| match &d.kind {
        DeclKind::Variant { name, items } if name.name == vname => Some(items),
        _ => None,
    }) else {
        let names = variant_names(s);
        let mut d = Diagnostic::error(Code::Variant, format!("the scenario has no variant `{vname}`"));
        d = match suggest(vname, names.iter().map(String::as_str)) {
            Some(x) => d.help(format!("did you mean `{x}`?")),
            None if names.is_empty() => d.help("this scenario declares no variants"),
            None => d.help(format!("variants: {}", names.join(", "))),
        };
        cx.push(d);
        return None;
    };
    for item in items {
        match item {
            VariantItem::Without(names) => {
                for n in names {
                    let before = decls.len();
                    decls.retain(|d| decl_key(&d.kind).is_none_or(|(_, k)| k != n.name));
                    if decls.len() == before {
                        cx.push(
                            Diagnostic::error(
                                Code::Variant,
                                format!("the base scenario has no region, sensor or drone `{}`", n.name),
                            )
                            .at(n.span, "nothing to remove")
                            .help("`without` names a region, sensor or drone of the base scenario"),
                        );
                    }
                }
            }
            VariantItem::Decl(d) => {
                if let Some(key) = decl_key(&d.kind) {
                    match decls.iter().position(|b| decl_key(&b.kind) == Some(key)) {
                        Some(i) => decls[i] = d.clone(),
                        None => decls.push(d.clone()),
                    }
                } else if let Some(k) = singleton_key(&d.kind) {
                    match decls.iter().position(|b| singleton_key(&b.kind) == Some(k)) {
                        Some(i) => decls[i] = d.clone(),
                        None => decls.push(d.clone()),
                    }
                } else {
                    decls.push(d.clone());
                }
            }
        }
    }
    Some(decls)
}

struct Geometry {
    width: u64,
    height: u64,
}

impl Geometry {
    fn cell(&self, cx: &mut Cx, c: &Cell) -> Option<u32> {
        let n = self.width * self.height;
        match c.at {
            CellRef::Index(i) if i < n => Some(i as u32),
            CellRef::Index(i) => {
                cx.push(
                    Diagnostic::error(
                        Code::Grid,
                        format!("cell {i} is outside the {} x {} grid", self.width, self.height),
                    )
                    .at(c.span, "outside the grid")
                    .help(format!("cells are numbered 0 to {} row by row from the top left", n - 1)),
                );
                None
            }
            CellRef::RowCol(r, col) if r < self.height && col < self.width => Some((r * self.width + col) as u32),
            CellRef::RowCol(r, col) => {
                cx.push(
                    Diagnostic::error(
                        Code::Grid,
                        format!("cell ({r},{col}) is outside the {} x {} grid", self.width, self.height),
                    )
                    .at(c.span, "outside the grid")
                    .help(format!(
                        "rows are 0 to {}, columns 0 to {}",
                        self.height - 1,
                        self.width - 1
                    )),
                );
                None
            }
        }
    }

    /// The cells of a set, sorted and deduplicated; `None` after reporting a problem.
    fn cells(&self, cx: &mut Cx, items: &[CellItem], what: &str) -> Option<Vec<u32>> {
        let mut out = Vec::new();
        let mut ok = true;
        for item in items {
            match item {
                CellItem::One(c) => match self.cell(cx, c) {
                    Some(i) => out.push(i),
                    None => ok = false,
                },
                CellItem::Range(a, b, sp) => {
                    let (Some(ia), Some(ib)) = (self.cell(cx, a), self.cell(cx, b)) else {
                        ok = false;
                        continue;
                    };
                    let w = self.width as u32;
                    match (a.at, b.at) {
                        (CellRef::Index(_), CellRef::Index(_)) => {
                            if ia > ib {
                                cx.push(empty_range(*sp, what));
                                ok = false;
                            }
                            out.extend(ia..=ib);
                        }
                        (CellRef::RowCol(..), CellRef::RowCol(..)) => {
                            let (r1, c1, r2, c2) = (ia / w, ia % w, ib / w, ib % w);
                            if r1 > r2 || c1 > c2 {
                                cx.push(empty_range(*sp, what));
                                ok = false;
                            }
                            for r in r1..=r2 {
                                for c in c1..=c2 {
                                    out.push(r * w + c);
                                }
                            }
                        }
                        _ => {
                            cx.push(
                                Diagnostic::error(Code::Grid, "a range mixes a cell number and a (row, col) cell")
                                    .at(*sp, "mixed range")
                                    .help("write `a..b` for numbered cells or `(r1,c1)..(r2,c2)` for a rectangle"),
                            );
                            ok = false;
                        }
                    }
                }
            }
        }
        out.sort_unstable();
        out.dedup();
        ok.then_some(out)
    }
}

fn empty_range(sp: Span, what: &str) -> Diagnostic {
    Diagnostic::error(Code::Grid, format!("this range in the {what} is empty"))
        .at(sp, "empty: its end comes before its start")
        .help("write the smaller cell first: `3..5`, or `(1,1)..(2,3)` from top-left to bottom-right")
}

/// Spans of each cell mentioned in a set, for pointing at the offending one.
fn cell_span(items: &[CellItem], geometry: &Geometry, cell: u32) -> Span {
    let mut cx = Cx::default();
    for item in items {
        if let Some(cs) = geometry.cells(&mut cx, std::slice::from_ref(item), "")
            && cs.binary_search(&cell).is_ok()
        {
            return item.span();
        }
    }
    items.first().map(CellItem::span).unwrap_or_default()
}

pub(super) fn check(decls: &[Decl], cx: &mut Cx) -> Option<GridSpec> {
    let mut grid: Option<&Decl> = None;
    let mut walls: Option<&Decl> = None;
    let mut alarms: Option<&Decl> = None;
    let mut slip: Option<&Decl> = None;
    let mut start: Option<&Decl> = None;
    for d in decls {
        match &d.kind {
            DeclKind::Grid { .. } => once(cx, &mut grid, d, "grid"),
            DeclKind::Walls(_) => once(cx, &mut walls, d, "walls"),
            DeclKind::Alarms(_) => once(cx, &mut alarms, d, "alarms"),
            DeclKind::Slip(_) => once(cx, &mut slip, d, "slip"),
            DeclKind::Start(_) => once(cx, &mut start, d, "start"),
            _ => {}
        }
    }
    let g = grid?;
    let DeclKind::Grid { width, height } = g.kind else { unreachable!() };
    if width == 0 || height == 0 || width.saturating_mul(height) > MAX_CELLS {
        cx.push(
            Diagnostic::error(Code::Grid, format!("a {width} x {height} grid is not supported"))
                .at(g.span, "grid size")
                .help(format!("width and height must be at least 1, with at most {MAX_CELLS} cells in all")),
        );
        return None;
    }
    let geo = Geometry { width, height };
    let n = (width * height) as usize;
    let mut ok = true;

    let mut wall = vec![false; n];
    let wall_items: &[CellItem] = match walls.map(|d| &d.kind) {
        Some(DeclKind::Walls(items)) => items,
        _ => &[],
    };
    match geo.cells(cx, wall_items, "walls") {
        Some(cs) => cs.iter().for_each(|&c| wall[c as usize] = true),
        None => ok = false,
    }
    let wall_span = |c: u32| cell_span(wall_items, &geo, c);

    // A set of cells that must avoid walls.
    let open_cells = |cx: &mut Cx, items: &[CellItem], what: &str| -> Option<Vec<u32>> {
        let cs = geo.cells(cx, items, what)?;
        let mut good = true;
        for &c in &cs {
            if wall[c as usize] {
                cx.push(
                    Diagnostic::error(Code::Grid, format!("the {what} includes cell {c}, which is a wall"))
                        .at(cell_span(items, &geo, c), "a wall cell")
                        .also(wall_span(c), "declared a wall here")
                        .help("walls are not states: remove the cell from one of the two declarations"),
                );
                good = false;
            }
        }
        good.then_some(cs)
    };

    let mut alarm = vec![false; n];
    if let Some(DeclKind::Alarms(items)) = alarms.map(|d| &d.kind) {
        match open_cells(cx, items, "alarms") {
            Some(cs) => cs.iter().for_each(|&c| alarm[c as usize] = true),
            None => ok = false,
        }
    }

    let slip_p = match slip.map(|d| &d.kind) {
        Some(DeclKind::Slip(p)) => {
            let before = cx.diags.len();
            let v = cx.prob(p, "slip probability");
            ok &= cx.diags.len() == before;
            v
        }
        _ => 1.0,
    };

    let start_dist = match start {
        None => {
            cx.push(
                Diagnostic::error(Code::Missing, "the gridworld has no start cell")
                    .at(g.keyword, "no `start` declaration")
                    .help("add `start 30`, or a distribution such as `start 30: 0.5, 31: 0.5`"),
            );
            None
        }
        Some(d) => match &d.kind {
            DeclKind::Start(ws) => cx.distribution(
                ws,
                d.span,
                "the start distribution",
                |c| c.span,
                |cx, c| {
                    let i = geo.cell(cx, c)?;
                    if wall[i as usize] {
                        cx.push(
                            Diagnostic::error(Code::Grid, format!("the robot cannot start in cell {i}: it is a wall"))
                                .at(c.span, "a wall cell")
                                .help("start in an open cell"),
                        );
                        return None;
                    }
                    Some(i)
                },
            ),
            _ => None,
        },
    };

    let mut props = Names::default();
    props.declare(cx, &Ident { name: ALARM.into(), span: Span::default() }, "proposition");
    let mut regions = Vec::new();
    let mut observers = Names::default();
    let mut sensors = Vec::new();
    let mut drones = Vec::new();
    for d in decls {
        match &d.kind {
            DeclKind::Region { name, cells } => {
                if name.name == ALARM {
                    cx.push(
                        Diagnostic::error(Code::DuplicateName, "`alarm` is the built-in proposition of alarm cells")
                            .at(name.span, "reserved proposition")
                            .help("declare alarm cells with `alarms ...` and pick another name for the region"),
                    );
                    ok = false;
                    continue;
                }
                let declared = props.declare(cx, name, "region");
                match (declared, open_cells(cx, cells, &format!("region `{}`", name.name))) {
                    (Some(_), Some(cs)) => regions.push((name.name.clone(), cs)),
                    _ => ok = false,
                }
            }
            DeclKind::Sensor { name, kind, cells, noise } => {
                let declared = observers.declare(cx, name, "sensor or drone");
                let cover = open_cells(cx, cells, &format!("coverage of sensor `{}`", name.name));
                let owner = match kind {
                    SensorKind::Binary => format!("sensor `{}`", name.name),
                    SensorKind::Precise => format!("the precise sensor `{}`", name.name),
                };
                let noise = noise_clauses(cx, noise, &owner, *kind == SensorKind::Binary);
                match (declared, cover, noise) {
                    (Some(_), Some(cover), Some((miss, false_alarm))) => {
                        sensors.push(Sensor { name: name.name.clone(), kind: *kind, cover, miss, false_alarm })
                    }
                    _ => ok = false,
                }
            }
            DeclKind::Drone { name, route, move_prob, camera, noise } => {
                let declared = observers.declare(cx, name, "sensor or drone");
                let before = cx.diags.len();
                let mp = cx.prob(move_prob, "move probability");
                let mut cells = Vec::new();
                for c in route {
                    if let Some(i) = geo.cell(cx, c) {
                        if wall[i as usize] {
                            cx.push(
                                Diagnostic::error(
                                    Code::Grid,
                                    format!("the route of drone `{}` passes through cell {i}, a wall", name.name),
                                )
                                .at(c.span, "a wall cell")
                                .also(wall_span(i), "declared a wall here")
                                .help("a drone's route must keep to open cells"),
                            );
                        }
                        cells.push((i, c.span));
                    }
                }
                for pair in cells.windows(2) {
                    let ((a, _), (b, sb)) = (pair[0], pair[1]);
                    let (ra, ca, rb, cb) = (a / width as u32, a % width as u32, b / width as u32, b % width as u32);
                    if ra.abs_diff(rb) + ca.abs_diff(cb) != 1 {
                        cx.push(
                            Diagnostic::error(
                                Code::Grid,
                                format!("drone `{}` cannot fly from cell {a} to cell {b} in one step", name.name),
                            )
                            .at(sb, "not next to the previous cell")
                            .help(
                                "consecutive route cells must be neighbours (north, south, east or west of each other)",
                            ),
                        );
                    }
                }
                let mut cam: Vec<Direction> = camera.iter().map(|(d, _)| *d).collect();
                cam.sort_unstable();
                cam.dedup();
                let noise = noise_clauses(cx, noise, &format!("the camera of drone `{}`", name.name), false);
                if let (Some(_), true, true, Some((miss, _))) =
                    (declared, cx.diags.len() == before, cells.len() == route.len(), noise)
                {
                    drones.push(Drone {
                        name: name.name.clone(),
                        route: cells.iter().map(|c| c.0).collect(),
                        move_prob: mp,
                        camera: cam,
                        miss,
                    });
                } else {
                    ok = false;
                }
            }
            _ => {}
        }
    }
    // Only when none is declared at all: a declaration with an error is reported already.
    let declared_observers = decls.iter().any(|d| matches!(d.kind, DeclKind::Sensor { .. } | DeclKind::Drone { .. }));
    if !declared_observers {
        cx.push(
            Diagnostic::warning(
                Code::NoObserver,
                "the gridworld has no sensors and no drones: the observer sees only time passing",
            )
            .at(g.keyword, "no observer")
            .help("declare `sensor NAME binary covers CELLS` or `drone NAME route CELLS move P`"),
        );
    }
    let noisy: Vec<Span> = decls
        .iter()
        .filter_map(|d| match &d.kind {
            DeclKind::Sensor { name, noise, .. } | DeclKind::Drone { name, noise, .. }
                if noise.iter().any(|n| n.prob.value > 0.0) =>
            {
                Some(name.span)
            }
            _ => None,
        })
        .collect();
    if noisy.len() > MAX_NOISY {
        let mut d = Diagnostic::error(
            Code::Limit,
            format!("{} noisy sensors and cameras, more than the {MAX_NOISY} opq accepts", noisy.len()),
        )
        .at(noisy[MAX_NOISY], "one too many");
        for &sp in &noisy[..MAX_NOISY] {
            d = d.also(sp, "noisy");
        }
        cx.push(d.help(format!(
            "each noisy reading doubles the symbols a move may emit; make at most {MAX_NOISY} of them noisy"
        )));
        ok = false;
    }
    let start_dist = start_dist?;
    ok.then_some(GridSpec {
        width: width as u32,
        height: height as u32,
        wall,
        alarm,
        slip: slip_p,
        start: start_dist,
        regions,
        sensors,
        drones,
    })
}

/// Warns about sensors and drones that tell the observer nothing new: an exact repeat of
/// another (a binary sensor is also repeated by a precise one with the same coverage),
/// or a binary sensor covering every open cell, which always reads `on`.
pub(super) fn redundant_observers(decls: &[Decl], g: &GridSpec, cx: &mut Cx) {
    let span_of = |name: &str| {
        decls.iter().find_map(|d| match &d.kind {
            DeclKind::Sensor { name: n, .. } | DeclKind::Drone { name: n, .. } if n.name == name => Some(n.span),
            _ => None,
        })
    };
    let open = g.wall.iter().filter(|w| !**w).count();
    for (i, s) in g.sensors.iter().enumerate() {
        let Some(sp) = span_of(&s.name) else { continue };
        // Noisy readings are drawn independently, so a noisy sensor repeats no other.
        let same = g.sensors.iter().enumerate().find(|&(j, o)| {
            j != i
                && !s.is_noisy()
                && !o.is_noisy()
                && o.cover == s.cover
                && ((o.kind == s.kind && j < i) || (o.kind == SensorKind::Precise && s.kind == SensorKind::Binary))
        });
        if let Some((_, o)) = same {
            let mut d = Diagnostic::warning(
                Code::UnusedSensor,
                format!("sensor `{}` tells the observer nothing that sensor `{}` does not", s.name, o.name),
            )
            .at(sp, "redundant sensor")
            .help(format!("remove `{}`, or change the cells it covers", s.name));
            if let Some(osp) = span_of(&o.name) {
                d = d.also(osp, "the same coverage here");
            }
            cx.push(d);
        } else if s.kind == SensorKind::Binary && s.cover.len() == open && !s.is_noisy() {
            cx.push(
                Diagnostic::warning(
                    Code::UnusedSensor,
                    format!("sensor `{}` covers every open cell, so it always reads `on`", s.name),
                )
                .at(sp, "never tells anything")
                .help("cover only the cells the observer should watch, or make the sensor `precise`"),
            );
        }
    }
    for (i, dr) in g.drones.iter().enumerate() {
        let Some(sp) = span_of(&dr.name) else { continue };
        // Drones that move at random move independently; only deterministic ones coincide.
        let deterministic = (dr.move_prob == 0.0 || dr.move_prob == 1.0) && dr.miss == 0.0;
        let same = g.drones[..i].iter().find(|o| {
            deterministic
                && o.miss == 0.0
                && o.route == dr.route
                && o.move_prob == dr.move_prob
                && o.camera == dr.camera
        });
        if let Some(o) = same {
            let mut d = Diagnostic::warning(
                Code::UnusedSensor,
                format!("drone `{}` repeats drone `{}`: same route, move probability and camera", dr.name, o.name),
            )
            .at(sp, "redundant drone")
            .help(format!("remove `{}`, or give it another route or camera", dr.name));
            if let Some(osp) = span_of(&o.name) {
                d = d.also(osp, "the same drone here");
            }
            cx.push(d);
        }
    }
}
