//! A name index of a parsed scenario: every declared name and every use of a name, with
//! spans. It needs only the AST (no checking), so the language server can navigate a
//! file that has semantic errors, and keep the index of the last file that parsed.

use super::ast::*;
use crate::diag::Span;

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
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Index {
    pub defs: Vec<Def>,
    pub refs: Vec<Ref>,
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
        ix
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
        let mut found = self.defs.iter().filter(|d| d.name == name && kinds.contains(&d.kind));
        let first = found.clone().find(|d| d.variant.is_none());
        first.or_else(|| found.next())
    }

    /// The declaration a use refers to.
    pub fn resolve(&self, r: &Ref) -> Option<&Def> {
        self.lookup(&r.name, r.kind.targets())
    }

    /// Every use that refers to `def` (by name and namespace).
    pub fn uses_of<'a>(&'a self, def: &'a Def) -> impl Iterator<Item = &'a Ref> + 'a {
        self.refs.iter().filter(move |r| r.name == def.name && r.kind.targets().contains(&def.kind))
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
