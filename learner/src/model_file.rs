//! The model directory written by `ivntr learn`: `model.json` (schema `ivntr.model/5`,
//! [`ModelManifest`]: the spec's hash, the feature layout, predicates, the pool they come
//! from — the body of an `ivntr.pool/5` manifest —, operators, samplers, the selection),
//! `classifiers.safetensors`
//! (the pool's base classifiers, names as in [`crate::pool_file`]), `samplers.safetensors`
//! (operator `k`'s Gaussian regressor as `S{k}.l{l}.weight|bias`, `S{k}.shift|scale`, its
//! acceptance classifier, when it has one, as `A{k}.…`) and `domain.pddl`.
//!
//! Loading trusts nothing in the files: besides the spec's hash and every tensor's shape it
//! checks the feature layout against the spec, refuses predicates the learner may not use (the
//! spec's `oracle` ones) or that are mistyped, operators whose variables are not their
//! controller's arguments or whose atoms are mistyped, and samplers that do not fit their
//! operator; each refusal is a [`FormatError`] naming the field, never a panic.

use crate::classifier::Error;
use crate::format_error::{Artifact, Entry, FormatError, parse};
use crate::manifest::{
    AcceptorEntry, AtomEntry, ModelManifest, OperatorEntry, PredicateEntry, SamplerEntry,
    SelectionEntry, SourceEntry, TypeLayout,
};
use crate::model::{Model, Source};
use crate::samplers::{GaussianSampler, OperatorSampler};
use crate::selection::Score;
use crate::tensors::{Loaded, Named};
use ivntr_compiler::Role;
use ivntr_compiler::ir::{Domain, LiftedAtom};
use ivntr_compiler::pddl;
use ivntr_planner::LiftedOperator;

/// Schema tag of `model.json`.
pub const SCHEMA: &str = "ivntr.model/5";

/// FNV-1a (64 bit) of the spec's text, as recorded in and checked against `model.json`.
pub fn spec_hash(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("fnv1a64:{h:016x}")
}

/// The files of a model, as bytes.
pub struct ModelFiles {
    /// `model.json`.
    pub manifest: String,
    /// `classifiers.safetensors`.
    pub classifiers: Vec<u8>,
    /// `samplers.safetensors`.
    pub samplers: Vec<u8>,
    /// `domain.pddl`.
    pub domain_pddl: String,
}

fn atoms(v: &[LiftedAtom]) -> Vec<AtomEntry> {
    v.iter().map(|a| (a.pred, a.args.clone())).collect()
}

/// The learned domain as PDDL: the model's predicates and operators.
pub fn domain_pddl(domain: &Domain, model: &Model) -> String {
    let ty = |t: usize| pddl::type_name(&domain.types[t].name);
    let preds: Vec<pddl::Predicate> = model
        .predicates
        .iter()
        .map(|(src, name, types)| pddl::Predicate {
            name: name.clone(),
            args: types
                .iter()
                .enumerate()
                .map(|(i, &t)| (format!("x{i}"), ty(t)))
                .collect(),
            comment: match src {
                Source::Spec(_) => "given".into(),
                Source::Invented(_) => "invented".into(),
            },
        })
        .collect();
    let atom = |op: &LiftedOperator, a: &LiftedAtom| {
        let mut s = format!("({}", model.predicates[a.pred].1);
        for &v in &a.args {
            s.push_str(&format!(" ?{}", op.vars[v].0));
        }
        s.push(')');
        s
    };
    let actions: Vec<pddl::Action> = model
        .operators
        .iter()
        .map(|op| pddl::Action {
            name: op.name.clone(),
            params: op.vars.iter().map(|(n, t)| (n.clone(), ty(*t))).collect(),
            pre: op
                .pre
                .iter()
                .map(|a| atom(op, a))
                .chain(
                    op.distinct
                        .iter()
                        .map(|&(i, j)| format!("(not (= ?{} ?{}))", op.vars[i].0, op.vars[j].0)),
                )
                .collect(),
            add: op.add.iter().map(|a| atom(op, a)).collect(),
            del: op.del.iter().map(|a| atom(op, a)).collect(),
        })
        .collect();
    let types: Vec<String> = domain
        .types
        .iter()
        .map(|t| pddl::type_name(&t.name))
        .collect();
    pddl::write_domain(
        &format!("learned by ivntr from the spec `{}`", domain.name),
        &format!("{}-learned", domain.name),
        &types,
        &preds,
        &actions,
    )
}

/// The spec's feature layout as recorded in `model.json`, and checked on loading.
fn layout(domain: &Domain) -> Vec<TypeLayout> {
    domain
        .types
        .iter()
        .map(|t| TypeLayout {
            ty: t.name.clone(),
            width: t.width,
            features: t
                .features
                .iter()
                .map(|f| (f.name.clone(), f.offset, f.kind.width()))
                .collect(),
        })
        .collect()
}

/// Encodes a model. `spec_text` is hashed into the manifest; `seed` recorded.
pub fn encode(
    domain: &Domain,
    model: &Model,
    spec_text: &str,
    seed: u64,
) -> Result<ModelFiles, Error> {
    let tname = |t: &usize| domain.types[*t].name.clone();
    let predicates = model
        .predicates
        .iter()
        .map(|(src, name, types)| PredicateEntry {
            name: name.clone(),
            types: types.iter().map(tname).collect(),
            source: match src {
                Source::Spec(p) => SourceEntry::Spec(domain.predicates[*p].name.clone()),
                Source::Invented(i) => SourceEntry::Pool(*i),
            },
        })
        .collect();
    let operators = model
        .operators
        .iter()
        .map(|op| OperatorEntry {
            name: op.name.clone(),
            controller: domain.controllers[op.controller].name.clone(),
            vars: op.vars.iter().map(|(n, t)| (n.clone(), tname(t))).collect(),
            pre: atoms(&op.pre),
            add: atoms(&op.add),
            del: atoms(&op.del),
            distinct: op.distinct.clone(),
        })
        .collect();
    let mut tensors = Named::default();
    let mut samplers = Vec::new();
    for (k, s) in model.samplers.iter().enumerate() {
        let Some(s) = s else {
            samplers.push(None);
            continue;
        };
        let g = &s.gaussian;
        tensors.push_network(&format!("S{k}"), &g.layers, &g.normaliser)?;
        let acceptor = match &s.acceptor {
            None => None,
            Some(a) => {
                tensors.push_network(&format!("A{k}"), &a.layers, &a.normaliser)?;
                Some(AcceptorEntry {
                    input_width: a.width(),
                    hidden: a.hidden(),
                    val_loss: a.val_loss as f64,
                })
            }
        };
        samplers.push(Some(SamplerEntry {
            controller: domain.controllers[g.controller].name.clone(),
            input_width: g.normaliser.shift.len(),
            hidden: g.layers[0].0.dims()[1],
            bounds: g.bounds.clone(),
            loss: g.loss as f64,
            acceptor,
        }));
    }
    let (score, climb) = &model.selection;
    let manifest = ModelManifest {
        schema: SCHEMA.into(),
        domain: domain.name.clone(),
        spec_hash: spec_hash(spec_text),
        seed,
        ivntr_version: env!("CARGO_PKG_VERSION").into(),
        ablations: model.ablations.clone(),
        feature_layout: layout(domain),
        predicates,
        operators,
        samplers,
        pool: crate::pool_file::body(domain, &model.pool),
        selection: SelectionEntry {
            stuck: score.stuck,
            missed: score.missed,
            by_steps: score.by_steps,
            unsound: score.unsound,
            by_near: score.by_near,
            by_length: score.by_length,
            added: climb.iter().map(|s| s.added).collect(),
            rehearsed: model.rehearsed,
            excluded: model.excluded.clone(),
            repaired: model.repaired.clone(),
        },
    };
    let mut text = serde_json::to_string_pretty(&manifest)
        .map_err(|e| Error::Msg(format!("model.json: {e}")))?;
    text.push('\n');
    Ok(ModelFiles {
        manifest: text,
        classifiers: crate::pool_file::weights(&model.pool)?,
        samplers: tensors.serialize()?,
        domain_pddl: domain_pddl(domain, model),
    })
}

/// Why a model cannot be loaded.
pub type LoadError = FormatError;

/// Loads a model for `domain` (whose spec text is `spec_text`) from its files' contents.
pub fn decode(
    domain: &Domain,
    spec_text: &str,
    manifest: &str,
    classifiers: &[u8],
    samplers: &[u8],
) -> Result<Model, FormatError> {
    let file = "model.json";
    let hash = spec_hash(spec_text);
    let m: ModelManifest = parse(manifest, file, Artifact::Model, SCHEMA, Some(&hash))?;
    let top = Entry::new(file, "the model");
    if m.domain != domain.name {
        return Err(top.err(format!("`domain` is not `{}`", domain.name)));
    }
    if m.feature_layout != layout(domain) {
        return Err(top.err(
            "`feature_layout` does not match the spec's (types, features, offsets or widths differ)",
        ));
    }
    let ct = Loaded::parse(classifiers, "classifiers.safetensors")?;
    let st = Loaded::parse(samplers, "samplers.safetensors")?;
    let pool = crate::pool_file::decode(domain, &m.pool, &ct, file)?;
    let mut predicates = Vec::new();
    for (i, p) in m.predicates.iter().enumerate() {
        let f = Entry::new(file, format!("predicate {}", i + 1));
        let src = Entry::new(file, format!("predicate {}'s source", i + 1));
        let types = crate::pool_file::type_ids(domain, &p.types, &f, "types")?;
        let source = match &p.source {
            SourceEntry::Spec(n) => {
                let id = domain
                    .pred_id(n)
                    .ok_or_else(|| src.err(format!("the spec has no predicate `{n}`")))?;
                let spec = &domain.predicates[id];
                if spec.role == Role::Oracle {
                    return Err(src.err(format!(
                        "`{n}` is an oracle predicate of the spec: a learned model may use only the given, goal and static ones"
                    )));
                }
                let want: Vec<usize> = spec.params.iter().map(|(_, t)| *t).collect();
                if types != want || p.name != spec.name {
                    return Err(f.err(format!("its name and types are not the spec's `{n}`'s")));
                }
                Source::Spec(id)
            }
            SourceEntry::Pool(k) => {
                let c = pool
                    .predicates
                    .get(*k)
                    .ok_or_else(|| src.err(format!("no pool candidate {k}")))?;
                if types != c.types || p.name != c.name {
                    return Err(f.err(format!(
                        "its name and types are not pool candidate {k}'s (`{}`)",
                        c.name
                    )));
                }
                Source::Invented(*k)
            }
        };
        if predicates.iter().any(|(s, _, _)| *s == source) {
            return Err(f.err("the same predicate twice"));
        }
        predicates.push((source, p.name.clone(), types));
    }
    for (id, p) in domain.predicates.iter().enumerate() {
        if p.role == Role::Goal && !predicates.iter().any(|(s, _, _)| *s == Source::Spec(id)) {
            return Err(top.err(format!(
                "`predicates` lacks the goal predicate `{}`: the model could not state a task's goal",
                p.name
            )));
        }
    }
    let operators = m
        .operators
        .iter()
        .enumerate()
        .map(|(i, o)| {
            operator(
                domain,
                &predicates,
                o,
                &Entry::new(file, format!("operator {}", i + 1)),
            )
        })
        .collect::<Result<Vec<_>, FormatError>>()?;
    if m.samplers.len() != operators.len() {
        return Err(top.err(format!(
            "{} samplers for {} operators (one entry per operator, `null` for none)",
            m.samplers.len(),
            operators.len()
        )));
    }
    let mut samplers = Vec::new();
    let clamp = m.ablations.input().clamp;
    for (k, (s, op)) in m.samplers.iter().zip(&operators).enumerate() {
        samplers.push(match s {
            None => None,
            Some(s) => {
                let mut s = sampler(
                    domain,
                    op,
                    &st,
                    k,
                    s,
                    &Entry::new(file, format!("sampler {k}")),
                )?;
                s.gaussian.normaliser.clamp = clamp;
                s.gaussian.turns = crate::samplers::turns(
                    &s.gaussian.bounds,
                    !m.ablations.has(crate::ablation::Ablation::Circular),
                );
                if let Some(a) = &mut s.acceptor {
                    a.normaliser.clamp = clamp;
                }
                Some(s)
            }
        });
    }
    let sel = &m.selection;
    Ok(Model {
        predicates,
        operators,
        samplers,
        pool,
        selection: (
            Score {
                stuck: sel.stuck,
                missed: sel.missed,
                by_steps: sel.by_steps,
                unsound: sel.unsound,
                by_near: sel.by_near,
                by_length: sel.by_length,
            },
            Vec::new(),
        ),
        ablations: m.ablations.clone(),
        rehearsed: sel.rehearsed,
        excluded: sel.excluded.clone(),
        repaired: sel.repaired.clone(),
    })
}

/// An operator of `model.json`, checked against its controller and the model's predicates.
fn operator(
    domain: &Domain,
    predicates: &[(Source, String, Vec<usize>)],
    o: &OperatorEntry,
    f: &Entry,
) -> Result<LiftedOperator, FormatError> {
    let cname = &o.controller;
    let controller = domain
        .controllers
        .iter()
        .position(|c| c.name == *cname)
        .ok_or_else(|| f.err(format!("the spec has no controller `{cname}`")))?;
    let vars: Vec<(String, usize)> = o
        .vars
        .iter()
        .map(|(n, t)| {
            domain.type_id(t).map(|t| (n.clone(), t)).ok_or_else(|| {
                f.err(format!(
                    "bad variable [{n:?}, {t:?}]: the spec has no type `{t}`"
                ))
            })
        })
        .collect::<Result<_, _>>()?;
    let args = &domain.controllers[controller].args;
    if vars.len() != args.len() || vars.iter().zip(args).any(|(v, a)| v.1 != a.1) {
        return Err(f.err(format!(
            "its variables do not match the arguments of controller `{cname}` ({})",
            args.iter()
                .map(|(n, t)| format!("{n}: {}", domain.types[*t].name))
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    let lifted = |key: &str, list: &[AtomEntry]| -> Result<Vec<LiftedAtom>, FormatError> {
        list.iter()
            .map(|(p, args)| {
                let Some((_, pname, ptypes)) = predicates.get(*p) else {
                    return Err(f.err(format!("`{key}`: no predicate {p}")));
                };
                let typed = args.len() == ptypes.len()
                    && args
                        .iter()
                        .zip(ptypes)
                        .all(|(&v, &t)| vars.get(v).is_some_and(|x| x.1 == t));
                if !typed {
                    return Err(f.err(format!(
                        "`{key}`: the atom [{p}, {args:?}] does not fit `{pname}`'s argument types"
                    )));
                }
                Ok(LiftedAtom {
                    pred: *p,
                    args: args.clone(),
                })
            })
            .collect()
    };
    for &(i, j) in &o.distinct {
        if i >= vars.len() || j >= vars.len() || i == j {
            return Err(f.err(format!("bad distinct pair [{i}, {j}]")));
        }
    }
    Ok(LiftedOperator {
        name: o.name.clone(),
        controller,
        pre: lifted("pre", &o.pre)?,
        add: lifted("add", &o.add)?,
        del: lifted("del", &o.del)?,
        vars,
        distinct: o.distinct.clone(),
    })
}

/// Operator `k`'s sampler, checked against the operator and its controller's parameter box.
fn sampler(
    domain: &Domain,
    op: &LiftedOperator,
    st: &Loaded,
    k: usize,
    s: &SamplerEntry,
    f: &Entry,
) -> Result<OperatorSampler, FormatError> {
    let ctrl = &domain.controllers[op.controller];
    if s.controller != ctrl.name {
        return Err(f.err(format!(
            "its controller is not its operator's (`{}`)",
            ctrl.name
        )));
    }
    let params = ctrl.params.len();
    if params == 0 {
        return Err(f.err(format!(
            "controller `{}` has no parameters to sample",
            ctrl.name
        )));
    }
    let bounds: Vec<(f64, f64)> = ctrl.params.iter().map(|b| (b.lo, b.hi)).collect();
    if s.bounds != bounds {
        return Err(f.err(format!(
            "`bounds` are not controller `{}`'s parameter box",
            ctrl.name
        )));
    }
    let types: Vec<usize> = op.vars.iter().map(|(_, t)| *t).collect();
    let width = crate::samplers::input_width(domain, &types);
    if s.input_width != width {
        return Err(f.err(format!(
            "input_width {} is not the width of its operator's objects' features ({width})",
            s.input_width
        )));
    }
    let hidden = s.hidden;
    if hidden == 0 || hidden > crate::tensors::MAX_HIDDEN {
        return Err(f.err(format!("hidden width {hidden} out of range")));
    }
    let (layers, normaliser) =
        st.network(&format!("S{k}"), &[width, hidden, hidden, 2 * params])?;
    let acceptor = match &s.acceptor {
        None => None,
        Some(a) => {
            if a.input_width != width + params {
                return Err(Entry::new("model.json", format!("sampler {k}'s acceptor"))
                    .err("input_width is not the features' and parameters' width"));
            }
            Some(st.classifier(
                &format!("A{k}"),
                width + params,
                a.hidden,
                a.val_loss as f32,
            )?)
        }
    };
    Ok(OperatorSampler {
        gaussian: GaussianSampler {
            controller: op.controller,
            normaliser,
            bounds,
            layers,
            loss: s.loss as f32,
            layout: crate::samplers::InputLayout::new(domain),
            // Read again from the box; a model learned with the ablation says so below.
            turns: crate::samplers::turns(&s.bounds, true),
        },
        acceptor,
    })
}

/// Why a task cannot be written as a problem of the learned domain.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// A classifier could not be evaluated on the task's initial state.
    #[error("{0}")]
    Classifier(#[from] ivntr_compiler::eval::RuntimeError),
    /// The task's goal uses a predicate the model lacks.
    #[error("the model has no predicate for the goal `{predicate}`")]
    NoGoalPredicate {
        /// The goal's predicate.
        predicate: String,
    },
}

/// A problem file for the learned domain: the task's objects, the model predicates' atoms that
/// hold in its initial state (classifiers for the invented ones), and its goal.
pub fn problem_pddl(
    domain: &Domain,
    model: &Model,
    task: &ivntr_compiler::state::Task,
    problem_name: &str,
) -> Result<String, ExportError> {
    use ivntr_planner::Abstraction;
    let mut abs = crate::model::LearnedAbstraction::new(domain, model);
    let s = &task.init;
    let names = &s.objects.names;
    let mut init = Vec::new();
    for (p, (_, name, types)) in model.predicates.iter().enumerate() {
        for args in crate::selection::tuples(types, s) {
            if abs.holds(p, &args, s)? {
                let mut a = format!("({name}");
                for o in &args {
                    a.push(' ');
                    a.push_str(&names[*o as usize]);
                }
                a.push(')');
                init.push(a);
            }
        }
    }
    let goal = task
        .goal
        .iter()
        .map(|g| {
            let p = model
                .spec_pred(g.pred)
                .ok_or_else(|| ExportError::NoGoalPredicate {
                    predicate: domain.predicates[g.pred].name.clone(),
                })?;
            Ok(pddl::ground_atom(&model.predicates[p].1, g, names))
        })
        .collect::<Result<Vec<_>, ExportError>>()?;
    Ok(pddl::write_problem(
        problem_name,
        &format!("{}-learned", domain.name),
        &pddl::objects(domain, &s.objects),
        &init,
        &goal,
    ))
}
