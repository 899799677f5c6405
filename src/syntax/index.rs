//! A name index of a parsed scenario: every declared name and every use of a name, with
//! spans. It needs only the AST (no checking), so the language server can navigate a
//! file that has semantic errors, and keep the index of the last file that parsed.

use super::ast::*;
use crate::diag::Span;
use std::collections::HashMap;

/// What a declaration declares.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DefKind {
    Scenario,
    State,
    Action,
    Label,
    Region,
    /// The built-in `alarm` proposition, "declared" by `alarms CELLS`.
    Alarm,
    Sensor,
    Drone,
    Variant,
    Task,
    Secret,
    StartState,
    StopAction,
}

impl DefKind {
    /// The word a person uses for it ("state", "region", ...).
    pub fn noun(self) -> &'static str {
        match self {
            DefKind::Scenario => "scenario",
            DefKind::State => "state",
            DefKind::Action => "action",
            DefKind::Label => "label",
            DefKind::Region => "region",
            DefKind::Alarm => "proposition",
            DefKind::Sensor => "sensor",
            DefKind::Drone => "drone",
            DefKind::Variant => "variant",
            DefKind::Task => "task",
            DefKind::Secret => "secret",
            DefKind::StartState => "start state",
            DefKind::StopAction => "stop action",
        }
    }
}

/// One declaration of a name.
#[derive(Clone, Debug, PartialEq)]
pub struct Def {
    pub name: String,
    pub kind: DefKind,
    /// The name as written (for `task` and `secret`: their keyword).
    pub name_span: Span,
    /// The whole declaration.
    pub decl_span: Span,
    /// The index (into [`Index::defs`]) of the variant this declaration belongs to.
    pub variant: Option<usize>,
}

/// The namespace a use of a name is looked up in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RefKind {
    State,
    Action,
    /// An atom of a formula: a state or label (explicit), a region or `alarm` (grid).
    Proposition,
    /// A name after `without`: a region, sensor or drone of the base scenario.
    Removable,
}

impl RefKind {
    /// The kinds of declaration a use of this kind may refer to.
    pub fn targets(self) -> &'static [DefKind] {
        match self {
            RefKind::State => &[DefKind::State],
            RefKind::Action => &[DefKind::Action],
            RefKind::Proposition => &[DefKind::State, DefKind::Label, DefKind::Region, DefKind::Alarm],
            RefKind::Removable => &[DefKind::Region, DefKind::Sensor, DefKind::Drone],
        }
    }
}

/// One use of a name.
#[derive(Clone, Debug, PartialEq)]
pub struct Ref {
    pub name: String,
    pub kind: RefKind,
    pub span: Span,
}

/// What is at a position: a declaration's name or a use of a name.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Target<'a> {
    Def(&'a Def),
    Ref(&'a Ref),
}

/// Every declaration and use of a name in a scenario, in file order.
///
/// Names are numbered once, when the index is built: each distinct name gets a dense id,
/// the declarations and uses of each id are listed, and each use is resolved. A lookup
/// then costs one hash of the name and a walk over the declarations of that name only,
/// and resolving the `i`-th use ([`Index::resolved`]) costs nothing.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Index {
    pub defs: Vec<Def>,
    pub refs: Vec<Ref>,
    names: Names,
}

/// The numbering of names of an [`Index`].
#[derive(Clone, Debug, Default, PartialEq)]
struct Names {
    id: HashMap<String, u32>,
    /// The declarations of name `n` are `defs[def_start[n]..def_start[n + 1]]`, indices
    /// into [`Index::defs`] in file order; the same for uses.
    def_start: Vec<u32>,
    defs: Vec<u32>,
    ref_start: Vec<u32>,
    refs: Vec<u32>,
    /// The declaration each use refers to.
    resolved: Vec<Option<u32>>,
}

impl Index {
    /// Walks the scenario.
    pub fn build(s: &Scenario) -> Index {
        let mut ix = Index::default();
        let whole = s.decls.iter().fold(s.name.span, |acc, d| acc.join(d.span));
        ix.def(&s.name, DefKind::Scenario, whole, None);
        for d in &s.decls {
            ix.decl(d, None);
        }
        ix.number_names();
        ix
    }

    /// Numbers the names, groups declarations and uses by name and resolves every use.
    fn number_names(&mut self) {
        let mut id: HashMap<String, u32> = HashMap::new();
        let mut number = |name: &str| -> u32 {
            if let Some(&n) = id.get(name) {
                return n;
            }
            let n = id.len() as u32;
            id.insert(name.to_string(), n);
            n
        };
        let def_keys: Vec<u32> = self.defs.iter().map(|d| number(&d.name)).collect();
        let ref_keys: Vec<u32> = self.refs.iter().map(|r| number(&r.name)).collect();
        let n = id.len();
        let (def_start, defs) = crate::sparse::group(n, &def_keys);
        let (ref_start, refs) = crate::sparse::group(n, &ref_keys);
        self.names = Names { id, def_start, defs, ref_start, refs, resolved: Vec::new() };
        let resolved =
            self.refs.iter().zip(&ref_keys).map(|(r, &k)| self.pick(k, r.kind.targets()).map(|d| d as u32)).collect();
        self.names.resolved = resolved;
    }

    /// The declarations of name id `n`, as indices into `defs`, in file order.
    fn defs_named(&self, n: u32) -> &[u32] {
        let n = n as usize;
        match (self.names.def_start.get(n), self.names.def_start.get(n + 1)) {
            (Some(&a), Some(&b)) => &self.names.defs[a as usize..b as usize],
            _ => &[],
        }
    }

    /// The uses of name id `n`, as indices into `refs`, in file order.
    fn refs_named(&self, n: u32) -> &[u32] {
        let n = n as usize;
        match (self.names.ref_start.get(n), self.names.ref_start.get(n + 1)) {
            (Some(&a), Some(&b)) => &self.names.refs[a as usize..b as usize],
            _ => &[],
        }
    }

    /// The declaration of name id `n` among `kinds`: a base declaration before one inside
    /// a variant.
    fn pick(&self, n: u32, kinds: &[DefKind]) -> Option<usize> {
        let mut found = self.defs_named(n).iter().map(|&d| d as usize).filter(|&d| kinds.contains(&self.defs[d].kind));
        let first = found.clone().find(|&d| self.defs[d].variant.is_none());
        first.or_else(|| found.next())
    }

    fn def(&mut self, id: &Ident, kind: DefKind, decl_span: Span, variant: Option<usize>) {
        self.defs.push(Def { name: id.name.clone(), kind, name_span: id.span, decl_span, variant });
    }

    fn use_(&mut self, id: &Ident, kind: RefKind) {
        self.refs.push(Ref { name: id.name.clone(), kind, span: id.span });
    }

    fn formula(&mut self, f: &Formula) {
        f.for_each_atom(&mut |a, span| {
            self.refs.push(Ref { name: a.to_string(), kind: RefKind::Proposition, span });
        });
    }

    fn decl(&mut self, d: &Decl, variant: Option<usize>) {
        let sp = d.span;
        let keyword = |name: &str| Ident { name: name.to_string(), span: d.keyword };
        match &d.kind {
            DeclKind::States(ids) => ids.iter().for_each(|i| self.def(i, DefKind::State, sp, variant)),
            DeclKind::Actions(ids) => ids.iter().for_each(|i| self.def(i, DefKind::Action, sp, variant)),
            DeclKind::Initial(ws) => ws.iter().for_each(|w| self.use_(&w.item, RefKind::State)),
            DeclKind::Transitions(rows) => {
                for row in rows {
                    self.use_(&row.state, RefKind::State);
                    row.actions.iter().for_each(|a| self.use_(a, RefKind::Action));
                    row.successors.iter().for_each(|w| self.use_(&w.item, RefKind::State));
                }
            }
            DeclKind::Label { name, states } => {
                self.def(name, DefKind::Label, sp, variant);
                states.iter().for_each(|s| self.use_(s, RefKind::State));
            }
            DeclKind::Observe(classes) => {
                classes.iter().flat_map(|c| &c.states).for_each(|s| self.use_(s, RefKind::State))
            }
            DeclKind::Noise(rows) => {
                for row in rows {
                    self.use_(&row.state, RefKind::State);
                    row.classes.iter().for_each(|w| self.use_(&w.item, RefKind::State));
                }
            }
            DeclKind::StartState(i) => self.def(i, DefKind::StartState, sp, variant),
            DeclKind::StopAction(i) => self.def(i, DefKind::StopAction, sp, variant),
            DeclKind::Alarms(_) => self.def(&keyword("alarm"), DefKind::Alarm, sp, variant),
            DeclKind::Region { name, .. } => self.def(name, DefKind::Region, sp, variant),
            DeclKind::Sensor { name, .. } => self.def(name, DefKind::Sensor, sp, variant),
            DeclKind::Drone { name, .. } => self.def(name, DefKind::Drone, sp, variant),
            DeclKind::Variant { name, items } => {
                let me = self.defs.len();
                self.def(name, DefKind::Variant, sp, variant);
                for item in items {
                    match item {
                        VariantItem::Without(names) => names.iter().for_each(|n| self.use_(n, RefKind::Removable)),
                        VariantItem::Decl(inner) => self.decl(inner, Some(me)),
                    }
                }
            }
            // The grammar allows only a sensor or a drone after `candidate`: one level.
            DeclKind::Candidate { decl, .. } => self.decl(decl, variant),
            DeclKind::Task(f) => {
                self.def(&keyword("task"), DefKind::Task, sp, variant);
                self.formula(f);
            }
            DeclKind::Secret(f) => {
                self.def(&keyword("secret"), DefKind::Secret, sp, variant);
                self.formula(f);
            }
            DeclKind::Grid { .. }
            | DeclKind::Walls(_)
            | DeclKind::Slip(_)
            | DeclKind::Start(_)
            | DeclKind::Objective(_)
            | DeclKind::Observer(_)
            | DeclKind::Thresholds(_)
            | DeclKind::Budget(_)
            | DeclKind::Model { .. } => {}
        }
    }

    /// The declaration name or use whose span contains `offset` (its end included, so
    /// that a cursor just after a name still finds it).
    pub fn at(&self, offset: usize) -> Option<Target<'_>> {
        let inside = |s: Span| s.start <= offset && offset <= s.end;
        if let Some(r) = self.refs.iter().find(|r| inside(r.span)) {
            return Some(Target::Ref(r));
        }
        self.defs
            .iter()
            .filter(|d| !matches!(d.kind, DefKind::Scenario | DefKind::Task | DefKind::Secret | DefKind::Alarm))
            .find(|d| inside(d.name_span))
            .map(Target::Def)
    }

    /// The declaration of `name` among `kinds`: a base declaration before one inside a variant.
    pub fn lookup(&self, name: &str, kinds: &[DefKind]) -> Option<&Def> {
        let &n = self.names.id.get(name)?;
        self.pick(n, kinds).map(|d| &self.defs[d])
    }

    /// The declaration a use refers to.
    pub fn resolve(&self, r: &Ref) -> Option<&Def> {
        self.lookup(&r.name, r.kind.targets())
    }

    /// The declaration the `i`-th use (of [`Index::refs`]) refers to, resolved when the
    /// index was built.
    pub fn resolved(&self, i: usize) -> Option<&Def> {
        let d = (*self.names.resolved.get(i)?)?;
        self.defs.get(d as usize)
    }

    /// Every declaration of `name`, in file order.
    pub fn defs_of<'a>(&'a self, name: &str) -> impl Iterator<Item = &'a Def> + 'a {
        let ids = self.names.id.get(name).map_or(&[][..], |&n| self.defs_named(n));
        ids.iter().map(|&d| &self.defs[d as usize])
    }

    /// Every use that refers to `def` (by name and namespace).
    pub fn uses_of<'a>(&'a self, def: &'a Def) -> impl Iterator<Item = &'a Ref> + 'a {
        let ids = self.names.id.get(&def.name).map_or(&[][..], |&n| self.refs_named(n));
        ids.iter().map(|&r| &self.refs[r as usize]).filter(move |r| r.kind.targets().contains(&def.kind))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SRC: &str = "scenario s\nstates a b\nactions go\ninitial a\ntransitions { a go -> b }\nlabel goal = b\nobserve { a | b }\ntask F goal\nsecret F a\n";

    fn text(span: Span) -> &'static str {
        &SRC[span.start..span.end]
    }

    #[test]
    fn declarations_and_uses_are_listed_with_spans() {
        let ix = Index::build(&crate::syntax::parse(SRC).unwrap());
        let kinds: Vec<(DefKind, &str)> = ix.defs.iter().map(|d| (d.kind, d.name.as_str())).collect();
        assert_eq!(
            kinds,
            [
                (DefKind::Scenario, "s"),
                (DefKind::State, "a"),
                (DefKind::State, "b"),
                (DefKind::Action, "go"),
                (DefKind::Label, "goal"),
                (DefKind::Task, "task"),
                (DefKind::Secret, "secret"),
            ]
        );
        for d in &ix.defs[1..] {
            assert_eq!(text(d.name_span), d.name);
        }
        let goal = ix.refs.iter().find(|r| r.name == "goal").unwrap();
        assert_eq!(goal.kind, RefKind::Proposition);
        assert_eq!(ix.resolve(goal).unwrap().kind, DefKind::Label);
        let b = ix.lookup("b", &[DefKind::State]).unwrap();
        assert_eq!(ix.uses_of(b).count(), 3, "transition target, label member, observe class");
    }

    #[test]
    fn hashed_lookups_agree_with_a_scan() {
        let src = "scenario g\ngrid 2 x 1\nstart 0\nregion A = 1\nregion B = 0\nsensor s binary covers 1\ntask F A\nsecret F B\nvariant v { without s B region B = 1 sensor s precise covers 0 }\nvariant w { region C = 0 }\n";
        let ix = Index::build(&crate::syntax::parse(src).unwrap());
        let scan = |name: &str, kinds: &[DefKind]| {
            let mut found = ix.defs.iter().filter(|d| d.name == name && kinds.contains(&d.kind));
            let first = found.clone().find(|d| d.variant.is_none());
            first.or_else(|| found.next())
        };
        for (i, r) in ix.refs.iter().enumerate() {
            assert_eq!(ix.resolved(i), scan(&r.name, r.kind.targets()), "{r:?}");
            assert_eq!(ix.resolve(r), ix.resolved(i));
        }
        let c = ix.lookup("C", &[DefKind::Region]).unwrap();
        assert!(c.variant.is_some(), "only declared inside a variant");
        assert_eq!(ix.lookup("B", &[DefKind::Region]).unwrap().variant, None, "the base declaration first");
        assert_eq!(ix.defs_of("B").count(), 2);
        assert_eq!(ix.lookup("nothing", &[DefKind::Region]), None);
        let s = ix.lookup("s", &[DefKind::Sensor]).unwrap();
        assert_eq!(ix.uses_of(s).count(), 1, "`without s`");
    }

    #[test]
    fn positions_find_names() {
        let ix = Index::build(&crate::syntax::parse(SRC).unwrap());
        let at = SRC.find("go -> b").unwrap();
        let Some(Target::Ref(r)) = ix.at(at + 1) else { panic!() };
        assert_eq!((r.name.as_str(), r.kind), ("go", RefKind::Action));
        let Some(Target::Def(d)) = ix.at(SRC.find("goal =").unwrap()) else { panic!() };
        assert_eq!(d.kind, DefKind::Label);
        assert_eq!(ix.at(SRC.find("transitions").unwrap() + 3), None);
    }

    #[test]
    fn variants_nest_their_declarations() {
        let src = "scenario g\ngrid 2 x 1\nstart 0\nregion A = 1\nsensor s binary covers 1\ntask F A\nsecret F A\nvariant v { without s sensor t binary covers 0 }\n";
        let ix = Index::build(&crate::syntax::parse(src).unwrap());
        let v = ix.defs.iter().position(|d| d.kind == DefKind::Variant).unwrap();
        let t = ix.lookup("t", &[DefKind::Sensor]).unwrap();
        assert_eq!(t.variant, Some(v));
        let s = ix.refs.iter().find(|r| r.kind == RefKind::Removable).unwrap();
        assert_eq!(ix.resolve(s).unwrap().kind, DefKind::Sensor);
    }
}
