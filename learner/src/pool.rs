//! The candidate pool: every accepted basic predicate of every group's search, with the
//! negated and quantified variants of the binary ones, minus candidates whose groundings are
//! identical on the data to an earlier one's; and the agreement of each with the spec's oracle
//! predicates on held-out states.

use crate::classifier::{Classifier, Error};
use crate::group::Group;
use crate::labels::{Effect, EffectVector, Encoder, groundings};
use crate::search::{GroupData, SearchConfig, SearchProgress, search_group};
use crate::transitions::Transitions;
use crate::variants::{Form, Table, distil_moves, operated_free};
use ivntr_compiler::ir::Domain;
use ivntr_compiler::state::State;
use ivntr_compiler::types::TypeId;
use ivntr_compiler::value::ObjId;

/// Settings of a whole invention run.
#[derive(Clone, Debug, PartialEq)]
pub struct InventConfig {
    /// Search of unary groups.
    pub unary: SearchConfig,
    /// Search of binary groups.
    pub binary: SearchConfig,
    /// Acceptance of a variant: its summed entropy guidance below this.
    pub variant_thresh: f64,
    /// Whether to add negated and quantified variants.
    pub variants: bool,
    /// Search only these groups (`None`: every group of [`searched_groups`]).
    pub groups: Option<Vec<Group>>,
}

impl InventConfig {
    /// The defaults, with every seed and the thread count set.
    pub fn new(seed: u64, threads: usize) -> Self {
        // The level cap starts at 1 and deepens once a level is exhausted (see `Tree`): the
        // budget bounds the search, and the true vectors of GripperOpen and Holding have four
        // entries.
        let unary = SearchConfig {
            budget: 96,
            max_level: 1,
            guidance_thresh: 0.1,
            loss_thresh: 0.05,
            seed,
            threads,
            ..SearchConfig::default()
        };
        // Binary groups' budgets grow with their rows (`rows_budget`): Climb-Measure's
        // (robot, target) group allows 9 rows, and development seed 4 found Close, a
        // four-entry vector, as its 196th candidate (3 · 9² = 243); with 128 its pool had no
        // Close and no ViewableArm, and it solved 80 / 24 instead of 96 / 56. Groups of up to
        // 6 rows (every group of Blocks and Measure-Mul) keep 128; Satellites' (satellite,
        // object) group allows 8 and gets 192.
        let binary = SearchConfig {
            budget: 128,
            rows_budget: 3,
            batch: 4,
            max_level: 1,
            guidance_thresh: 0.1,
            loss_thresh: 0.05,
            train: crate::training::TrainConfig {
                hidden: 64,
                steps: 1000,
                ..crate::training::TrainConfig::default()
            },
            seed,
            threads,
            ..SearchConfig::default()
        };
        InventConfig {
            unary,
            binary,
            variant_thresh: 0.1,
            variants: true,
            groups: None,
        }
    }
}

impl InventConfig {
    /// The defaults with the spec's `learn` settings applied.
    pub fn for_domain(domain: &Domain, seed: u64, threads: usize) -> Self {
        let mut c = InventConfig::new(seed, threads);
        let l = &domain.learn;
        let set = |dst: &mut usize, v: Option<u64>| {
            if let Some(v) = v {
                *dst = v as usize;
            }
        };
        set(&mut c.unary.budget, l.unary_budget);
        set(&mut c.binary.budget, l.binary_budget);
        // A budget the spec states is the budget of every group.
        if l.unary_budget.is_some() {
            c.unary.rows_budget = 0;
        }
        if l.binary_budget.is_some() {
            c.binary.rows_budget = 0;
        }
        set(&mut c.unary.train.steps, l.unary_steps);
        set(&mut c.binary.train.steps, l.binary_steps);
        set(&mut c.unary.train.hidden, l.unary_hidden);
        set(&mut c.binary.train.hidden, l.binary_hidden);
        set(&mut c.unary.max_level, l.max_level);
        set(&mut c.binary.max_level, l.max_level);
        if let Some(g) = l.guidance {
            c.unary.guidance_thresh = g;
            c.binary.guidance_thresh = g;
            c.variant_thresh = g;
        }
        if let Some(x) = l.loss {
            c.unary.loss_thresh = x as f32;
            c.binary.loss_thresh = x as f32;
        }
        c
    }

    /// These settings with the input encodings ([`crate::ablation::Ablations::input`]), the
    /// probes and the flat-first classifiers that `ablations` switch off; the other ablations
    /// are not invention's.
    pub fn ablate(mut self, ablations: &crate::ablation::Ablations) -> Self {
        self.unary.input = ablations.input();
        self.binary.input = ablations.input();
        let probe = !ablations.has(crate::ablation::Ablation::Probes);
        self.unary.probe = probe;
        self.binary.probe = probe;
        let flat_first = !ablations.has(crate::ablation::Ablation::FlatFirst);
        self.unary.flat_first = flat_first;
        self.binary.flat_first = flat_first;
        self
    }
}

/// The best match of a candidate among the oracle predicates.
#[derive(Clone, Debug, PartialEq)]
pub struct Agreement {
    /// The oracle predicate.
    pub predicate: String,
    /// For each of the oracle predicate's arguments, which candidate argument it is.
    pub order: Vec<usize>,
    /// Fraction of held-out groundings on which the two agree.
    pub fraction: f64,
}

/// A predicate of the pool.
#[derive(Clone, Debug)]
pub struct Invented {
    /// Its name (`P1`, `P2`, …).
    pub name: String,
    /// The index of its base classifier in [`Pool::bases`].
    pub base: usize,
    /// How it is computed from the base.
    pub form: Form,
    /// Argument types (of the free arguments).
    pub types: Vec<TypeId>,
    /// Which controller argument of its type each argument binds to.
    pub binding: Vec<usize>,
    /// Its effect vector (searched for a basic predicate, distilled for a variant).
    pub vector: EffectVector,
    /// The summed guidance that accepted it.
    pub guidance: f64,
    /// Best agreement with an oracle predicate, if the spec has one of its types.
    pub agreement: Option<Agreement>,
}

/// A trained base classifier with its group and search record.
#[derive(Clone, Debug)]
pub struct Base {
    /// Its group.
    pub group: Group,
    /// Its effect vector.
    pub vector: EffectVector,
    /// The classifier.
    pub classifier: Classifier,
    /// How the classifier reads a grounding (ivntr's encodings unless ablated).
    pub input: crate::ablation::Input,
}

impl Base {
    /// The encoder of its groundings.
    pub fn encoder(&self, domain: &Domain) -> Encoder {
        Encoder::with_input(domain, &self.group, self.input)
    }
}

/// The invented pool.
#[derive(Clone, Debug, Default)]
pub struct Pool {
    /// Base classifiers (every accepted basic predicate).
    pub bases: Vec<Base>,
    /// The pool's predicates, bases first within each group, then their variants.
    pub predicates: Vec<Invented>,
    /// Per group searched: the group, candidates evaluated, accepted, and seconds.
    pub groups: Vec<GroupReport>,
}

/// What the search of one group did.
#[derive(Clone, Debug, PartialEq)]
pub struct GroupReport {
    /// The group.
    pub group: Group,
    /// Candidate vectors trained.
    pub evaluated: usize,
    /// Of those, accepted.
    pub accepted: usize,
    /// How many of those probes induced ([`crate::search::induced_vectors`]): the first ones,
    /// and with conjunctions also the last ones.
    pub induced: usize,
    /// Wall time of its search.
    pub seconds: f64,
    /// Every vector trained, in order, with its summed guidance, validation loss and whether
    /// it was accepted: what the search tried.
    pub tried: Vec<(EffectVector, f64, f32, bool)>,
}

/// The groups searched: every group of [`Group::enumerate`] but the mirror images of binary
/// ones (`(t2, t1)` with swapped bindings is the same predicate with its arguments swapped;
/// the reference searches both), binary first as in the reference, and only groups with a
/// row the data allows.
pub fn searched_groups(domain: &Domain, t: &Transitions) -> Vec<Group> {
    let mut out: Vec<Group> = Vec::new();
    for g in Group::enumerate(domain) {
        if g.types.len() == 2 {
            let mirror = Group {
                types: vec![g.types[1], g.types[0]],
                binding: vec![g.binding[1], g.binding[0]],
            };
            if out.contains(&mirror) {
                continue;
            }
        }
        if crate::search::allowed_rows(domain, t, &g)
            .iter()
            .any(|&a| a)
        {
            out.push(g);
        }
    }
    out.sort_by_key(|g| std::cmp::Reverse(g.types.len()));
    out
}

/// The states a check runs on: before and after each of the chosen transitions.
fn states<'a>(t: &'a Transitions, chosen: &'a [usize]) -> impl Iterator<Item = &'a State> {
    chosen
        .iter()
        .flat_map(move |&i| [&t.all[i].before, &t.all[i].after])
}

/// The base classifier's tables over the given states.
pub(crate) fn tables(domain: &Domain, base: &Base, states: &[&State]) -> Result<Vec<Table>, Error> {
    let encoder = base.encoder(domain);
    let mut rows = Vec::new();
    let mut all = Vec::new();
    for s in states {
        let gs = groundings(&base.group, s);
        for g in &gs {
            encoder.encode(s, g, &mut rows);
        }
        all.push(gs);
    }
    let mut values = base.classifier.predict(&rows)?.into_iter();
    Ok(all
        .into_iter()
        .map(|gs| {
            let v: Vec<bool> = values.by_ref().take(gs.len()).collect();
            Table::new(gs, v)
        })
        .collect())
}

/// Every grounding of argument types in a state (distinct objects).
pub(crate) fn free_groundings(types: &[TypeId], state: &State) -> Vec<Vec<ObjId>> {
    match types {
        [] => vec![Vec::new()],
        _ => groundings(
            &Group {
                types: types.to_vec(),
                binding: vec![0; types.len()],
            },
            state,
        ),
    }
}

/// An accepted basic predicate of a group's search.
#[derive(Clone, Debug)]
pub struct Accepted {
    /// Its effect vector.
    pub vector: EffectVector,
    /// Its classifier.
    pub classifier: Classifier,
    /// Its summed guidance.
    pub guidance: f64,
}

/// What the search of one group produced: its report and its accepted candidates. The pool is
/// a function of these (in group order) and the transitions, so a run can keep them as it goes
/// ([`GroupStore`]) and pick up where it stopped.
#[derive(Clone, Debug)]
pub struct GroupResult {
    /// What the search did.
    pub report: GroupReport,
    /// The accepted candidates, in the order they were evaluated.
    pub accepted: Vec<Accepted>,
}

/// Why a store could not keep what it was handed (the caller's I/O error, whatever its type).
pub type StoreError = Box<dyn std::error::Error + Send + Sync>;

/// Where finished groups are kept between runs (an invention checkpoint). Invention asks the
/// store before searching a group and hands it every group it finishes; the store decides
/// where the bytes go ([`crate::pool_file::encode_group`]). The learner does no I/O itself.
pub trait GroupStore {
    /// The result of group `index` (of [`searched_groups`]) from an earlier run, if kept.
    fn load(&mut self, index: usize, group: &Group) -> Option<GroupResult>;
    /// Keeps the result of group `index`.
    fn save(&mut self, index: usize, result: &GroupResult) -> Result<(), StoreError>;
}

/// A store that keeps nothing.
pub struct NoStore;

impl GroupStore for NoStore {
    fn load(&mut self, _: usize, _: &Group) -> Option<GroupResult> {
        None
    }
    fn save(&mut self, _: usize, _: &GroupResult) -> Result<(), StoreError> {
        Ok(())
    }
}

/// The groups an invention run searches, in order.
pub fn groups_of(domain: &Domain, t: &Transitions, cfg: &InventConfig) -> Vec<Group> {
    match &cfg.groups {
        Some(g) => g.clone(),
        None => searched_groups(domain, t),
    }
}

/// Searches one group (index `gi` of [`groups_of`], for the progress reports).
pub fn search_one(
    domain: &Domain,
    t: &Transitions,
    cfg: &InventConfig,
    gi: usize,
    group: &Group,
    progress: &(dyn Fn(usize, &Group, SearchProgress) + Sync),
) -> Result<GroupResult, Error> {
    let start = std::time::Instant::now();
    let scfg = if group.types.len() == 2 {
        &cfg.binary
    } else {
        &cfg.unary
    };
    let data = GroupData::new(domain, t, group, scfg)?;
    let scfg = &scfg.for_group(data.allowed.iter().filter(|&&a| a).count());
    let found = search_group(&data, scfg, &|p| progress(gi, group, p))?;
    let report = GroupReport {
        group: group.clone(),
        evaluated: found.len(),
        accepted: found.iter().filter(|c| c.accepted).count(),
        induced: found.iter().filter(|c| c.induced).count(),
        // Reported, never decided on: the pool does not depend on it.
        seconds: start.elapsed().as_secs_f64(),
        tried: found
            .iter()
            .map(|c| {
                (
                    c.vector.clone(),
                    c.guidance.iter().sum(),
                    c.classifier.val_loss,
                    c.accepted,
                )
            })
            .collect(),
    };
    let accepted = found
        .into_iter()
        .filter(|c| c.accepted)
        .map(|c| Accepted {
            guidance: c.guidance.iter().sum(),
            vector: c.vector,
            // The search trained on embedded inputs; the pool's classifiers read raw ones.
            classifier: Classifier {
                clouds: data.clouds.clone(),
                ..c.classifier
            },
        })
        .collect();
    Ok(GroupResult { report, accepted })
}

/// Runs the search of every group, then builds the pool. `progress` hears from each group
/// (its index in [`searched_groups`]) after every trained batch.
pub fn invent(
    domain: &Domain,
    t: &Transitions,
    cfg: &InventConfig,
    progress: &(dyn Fn(usize, &Group, SearchProgress) + Sync),
) -> Result<Pool, Error> {
    invent_with(domain, t, cfg, progress, &mut NoStore)
}

/// [`invent`], taking finished groups from `store` and handing it each group it searches. The
/// pool is the same bytes whether a group was searched now or loaded.
pub fn invent_with(
    domain: &Domain,
    t: &Transitions,
    cfg: &InventConfig,
    progress: &(dyn Fn(usize, &Group, SearchProgress) + Sync),
    store: &mut dyn GroupStore,
) -> Result<Pool, Error> {
    let mut results = Vec::new();
    for (gi, group) in groups_of(domain, t, cfg).into_iter().enumerate() {
        let result = match store.load(gi, &group) {
            Some(r) if r.report.group == group => {
                let scfg = if group.types.len() == 2 {
                    &cfg.binary
                } else {
                    &cfg.unary
                };
                progress(
                    gi,
                    &group,
                    SearchProgress {
                        evaluated: r.report.evaluated.max(scfg.budget),
                        accepted: r.accepted.len(),
                        budget: r.report.evaluated.max(scfg.budget),
                    },
                );
                r
            }
            _ => {
                let r = search_one(domain, t, cfg, gi, &group, progress)?;
                store
                    .save(gi, &r)
                    .map_err(|e| Error::Msg(format!("keeping a finished group: {e}")))?;
                r
            }
        };
        results.push(result);
    }
    assemble(domain, t, cfg, results)
}

/// The pool from the groups' results, in group order: every accepted candidate as a base with
/// its variants, equivalent candidates pruned, names given, agreement with the oracle measured.
pub fn assemble(
    domain: &Domain,
    t: &Transitions,
    cfg: &InventConfig,
    results: Vec<GroupResult>,
) -> Result<Pool, Error> {
    let mut pool = Pool::default();
    for GroupResult { report, accepted } in results {
        let group = report.group.clone();
        pool.groups.push(report);
        for c in accepted {
            let base = pool.bases.len();
            pool.predicates.push(Invented {
                name: String::new(),
                base,
                form: Form::BASIC,
                types: group.types.clone(),
                binding: group.binding.clone(),
                vector: c.vector.clone(),
                guidance: c.guidance,
                agreement: None,
            });
            let input = if group.types.len() == 2 {
                cfg.binary.input
            } else {
                cfg.unary.input
            };
            let mut classifier = c.classifier;
            // A classifier loaded from a checkpoint clamps by default; its key binds it to
            // these settings.
            classifier.normaliser.clamp = input.clamp;
            pool.bases.push(Base {
                group: group.clone(),
                vector: c.vector,
                classifier,
                input,
            });
            if cfg.variants && group.types.len() == 2 {
                add_variants(domain, t, &mut pool, base, cfg.variant_thresh)?;
            }
        }
    }
    dedup(domain, t, &mut pool)?;
    for (i, p) in pool.predicates.iter_mut().enumerate() {
        p.name = format!("P{}", i + 1);
    }
    agreements(domain, t, &mut pool)?;
    Ok(pool)
}

/// Most arguments of type `ty` any controller has.
fn most_of(domain: &Domain, ty: TypeId) -> usize {
    domain
        .controllers
        .iter()
        .map(|c| c.args.iter().filter(|(_, u)| *u == ty).count())
        .max()
        .unwrap_or(0)
}

fn add_variants(
    domain: &Domain,
    t: &Transitions,
    pool: &mut Pool,
    base: usize,
    thresh: f64,
) -> Result<(), Error> {
    add_forms(domain, t, pool, base, thresh, &Form::variants())
}

/// Adds the candidates `forms` make of base `base` whose effect vectors, distilled from the
/// base's values on the transitions, have a summed entropy below `thresh`, change something
/// and allow a precondition. A form with one free argument is bound, in turn, to each
/// controller-argument index of its type.
pub(crate) fn add_forms(
    domain: &Domain,
    t: &Transitions,
    pool: &mut Pool,
    base: usize,
    thresh: f64,
    forms: &[Form],
) -> Result<(), Error> {
    let b = &pool.bases[base];
    let arity = b.group.types.len();
    let every: Vec<usize> = (0..t.all.len()).collect();
    let befores: Vec<&State> = t.all.iter().map(|tr| &tr.before).collect();
    let afters: Vec<&State> = t.all.iter().map(|tr| &tr.after).collect();
    let (tb, ta) = (tables(domain, b, &befores)?, tables(domain, b, &afters)?);
    let m = domain.controllers.len();
    let mut found = Vec::new();
    for &form in forms {
        let free = form.free(arity);
        let types: Vec<TypeId> = free.iter().map(|&k| b.group.types[k]).collect();
        // Free arguments keep the base binding when nothing is quantified; otherwise the one
        // free argument is re-bound to each controller-argument index of its type.
        let bindings: Vec<Vec<usize>> = match free.as_slice() {
            [_, _] => vec![b.group.binding.clone()],
            [k] => (0..most_of(domain, b.group.types[*k]).max(1))
                .map(|i| vec![i])
                .collect(),
            _ => vec![Vec::new()],
        };
        for binding in bindings {
            let free_group = (!types.is_empty()).then(|| Group {
                types: types.clone(),
                binding: binding.clone(),
            });
            let mut steps = Vec::new();
            for &i in &every {
                let tr = &t.all[i];
                let Some(g) = operated_free(domain, &types, &binding, tr.controller, &tr.objects)
                else {
                    continue;
                };
                let twin = free_group
                    .as_ref()
                    .and_then(|fg| fg.twin(domain, tr.controller, &tr.objects))
                    .map(|tw| {
                        (
                            tb[i].value(&b.group, &form, &tr.before, &tw),
                            ta[i].value(&b.group, &form, &tr.after, &tw),
                        )
                    });
                steps.push((
                    tr.controller,
                    tb[i].value(&b.group, &form, &tr.before, &g),
                    ta[i].value(&b.group, &form, &tr.after, &g),
                    twin,
                ));
            }
            let d = distil_moves(m, &steps);
            if d.guidance < thresh && d.vector.iter().any(|e| *e != Effect::None) && d.precondition
            {
                found.push(Invented {
                    name: String::new(),
                    base,
                    form,
                    types: types.clone(),
                    binding,
                    vector: d.vector,
                    guidance: d.guidance,
                    agreement: None,
                });
            }
        }
    }
    pool.predicates.extend(found);
    Ok(())
}

/// Truth values of a pool predicate over every grounding of its types in each state.
fn signature(
    domain: &Domain,
    pool: &Pool,
    p: &Invented,
    states: &[&State],
    cache: &mut std::collections::HashMap<usize, Vec<Table>>,
) -> Result<Vec<bool>, Error> {
    let b = &pool.bases[p.base];
    if let std::collections::hash_map::Entry::Vacant(e) = cache.entry(p.base) {
        e.insert(tables(domain, b, states)?);
    }
    let tabs = &cache[&p.base];
    let mut out = Vec::new();
    for (s, tab) in states.iter().zip(tabs) {
        for g in free_groundings(&p.types, s) {
            out.push(tab.value(&b.group, &p.form, s, &g));
        }
    }
    Ok(out)
}

/// Drops every predicate whose truth values over all groundings of the validation states equal
/// an earlier predicate's with the same argument types (reference equivalence pruning).
pub(crate) fn dedup(domain: &Domain, t: &Transitions, pool: &mut Pool) -> Result<(), Error> {
    let states: Vec<&State> = states(t, &t.val).collect();
    let mut cache = std::collections::HashMap::new();
    let mut seen: Vec<(Vec<TypeId>, Vec<bool>)> = Vec::new();
    let mut keep = Vec::new();
    for p in &pool.predicates {
        let sig = signature(domain, pool, p, &states, &mut cache)?;
        let key = (p.types.clone(), sig);
        let dup = seen.contains(&key);
        if !dup {
            seen.push(key);
        }
        keep.push(!dup);
    }
    let mut k = keep.into_iter();
    pool.predicates.retain(|_| k.next().unwrap_or(false));
    Ok(())
}

/// Each predicate's best agreement with an oracle predicate on the validation states (the
/// held-out demonstrations').
pub(crate) fn agreements(domain: &Domain, t: &Transitions, pool: &mut Pool) -> Result<(), Error> {
    let states: Vec<&State> = states(t, &t.val).collect();
    let all: Vec<usize> = (0..pool.predicates.len()).collect();
    let found = crate::agreement::best_matches(domain, pool, &all, &states)?;
    for (p, m) in pool.predicates.iter_mut().zip(found) {
        p.agreement = m.map(|m| Agreement {
            predicate: domain.predicates[m.oracle].name.clone(),
            order: m.order,
            fraction: m.confusion.accuracy(),
        });
    }
    Ok(())
}

impl Pool {
    /// The true groundings of every pool predicate (by index) in each state.
    pub fn atoms(
        &self,
        domain: &Domain,
        states: &[&State],
    ) -> Result<Vec<std::collections::BTreeSet<crate::operators::GroundAtom>>, Error> {
        let mut out = vec![std::collections::BTreeSet::new(); states.len()];
        let mut cache = std::collections::HashMap::new();
        for (pi, p) in self.predicates.iter().enumerate() {
            let b = &self.bases[p.base];
            if let std::collections::hash_map::Entry::Vacant(e) = cache.entry(p.base) {
                e.insert(tables(domain, b, states)?);
            }
            let tabs = &cache[&p.base];
            for ((s, tab), set) in states.iter().zip(tabs).zip(out.iter_mut()) {
                for g in free_groundings(&p.types, s) {
                    if tab.value(&b.group, &p.form, s, &g) {
                        set.insert((pi, g));
                    }
                }
            }
        }
        Ok(out)
    }
}

impl Pool {
    /// Base classifier `base`'s values over every grounding of its group in `state`: one
    /// batched forward pass, from which [`Table::value`] answers every candidate on that base.
    pub fn table(&self, domain: &Domain, base: usize, state: &State) -> Result<Table, Error> {
        Ok(tables(domain, &self.bases[base], &[state])?.remove(0))
    }

    /// Whether pool predicate `pi` holds at `args` in `state`.
    pub fn holds(
        &self,
        domain: &Domain,
        pi: usize,
        args: &[ObjId],
        state: &State,
    ) -> Result<bool, Error> {
        let p = &self.predicates[pi];
        let b = &self.bases[p.base];
        let arity = b.group.types.len();
        let free = p.form.free(arity);
        // The base groundings the value depends on: the free arguments fixed, the quantified
        // ones ranging over their type.
        let gs: Vec<Vec<ObjId>> = groundings(&b.group, state)
            .into_iter()
            .filter(|g| free.iter().zip(args).all(|(&k, &o)| g[k] == o))
            .collect();
        let encoder = b.encoder(domain);
        let mut rows = Vec::new();
        for g in &gs {
            encoder.encode(state, g, &mut rows);
        }
        let values = b.classifier.predict(&rows)?;
        Ok(Table::new(gs, values).value(&b.group, &p.form, state, args))
    }
}
