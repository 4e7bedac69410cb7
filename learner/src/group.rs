//! Typed predicate groups: argument types (arity 1 or 2) and the variable binding that says
//! which of a controller's arguments each predicate argument is (`ent_idx` in the reference).

use ivntr_compiler::ir::Domain;
use ivntr_compiler::types::TypeId;
use ivntr_compiler::value::ObjId;

/// A typed predicate group.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Group {
    /// Argument types.
    pub types: Vec<TypeId>,
    /// For argument k: which argument of type `types[k]` among the controller's arguments it
    /// binds to (0 = the first of that type).
    pub binding: Vec<usize>,
}

impl Group {
    /// Every group of arity 1 and 2 over the domain's types, with every binding some controller
    /// can realise. The data prunes further (see [`crate::labels`]).
    pub fn enumerate(domain: &Domain) -> Vec<Group> {
        let nt = domain.types.len();
        // Most arguments of each type any controller has.
        let mut most = vec![0usize; nt];
        for c in &domain.controllers {
            for (t, m) in most.iter_mut().enumerate() {
                *m = (*m).max(c.args.iter().filter(|(_, u)| *u == t).count());
            }
        }
        let mut out = Vec::new();
        for (t, &m) in most.iter().enumerate() {
            for b in 0..m.max(1) {
                out.push(Group {
                    types: vec![t],
                    binding: vec![b],
                });
            }
        }
        for t1 in 0..nt {
            for t2 in 0..nt {
                for b1 in 0..most[t1].max(1) {
                    for b2 in 0..most[t2].max(1) {
                        if t1 == t2 && b1 == b2 {
                            continue; // the same object twice
                        }
                        out.push(Group {
                            types: vec![t1, t2],
                            binding: vec![b1, b2],
                        });
                    }
                }
            }
        }
        out
    }

    /// The grounding a step of a controller operates on: argument k is the `binding[k]`-th
    /// object of type `types[k]` among the step's objects. A unary group whose type occurs once
    /// among them uses that object whatever the binding, as in the reference.
    pub fn operated(
        &self,
        domain: &Domain,
        controller: usize,
        objects: &[ObjId],
    ) -> Option<Vec<ObjId>> {
        let args = &domain.controllers[controller].args;
        let of_type = |t: TypeId| -> Vec<ObjId> {
            args.iter()
                .zip(objects)
                .filter(|((_, u), _)| *u == t)
                .map(|(_, &o)| o)
                .collect()
        };
        if self.types.len() == 1 {
            let objs = of_type(self.types[0]);
            return match objs.len() {
                0 => None,
                1 => Some(vec![objs[0]]),
                _ => objs.get(self.binding[0]).map(|&o| vec![o]),
            };
        }
        let mut g = Vec::with_capacity(2);
        for (k, &t) in self.types.iter().enumerate() {
            g.push(*of_type(t).get(self.binding[k])?);
        }
        (g[0] != g[1]).then_some(g)
    }

    /// The controller-argument positions the group's arguments bind to in a step of
    /// `controller` (see [`Group::operated`]), or `None` when it has no object to bind.
    pub fn positions(&self, domain: &Domain, controller: usize) -> Option<Vec<usize>> {
        let args = &domain.controllers[controller].args;
        let of_type =
            |t: TypeId| -> Vec<usize> { (0..args.len()).filter(|&i| args[i].1 == t).collect() };
        if self.types.len() == 1 {
            let pos = of_type(self.types[0]);
            return match pos.len() {
                0 => None,
                1 => Some(vec![pos[0]]),
                _ => pos.get(self.binding[0]).map(|&i| vec![i]),
            };
        }
        let mut out = Vec::with_capacity(2);
        for (k, &t) in self.types.iter().enumerate() {
            out.push(*of_type(t).get(self.binding[k])?);
        }
        (out[0] != out[1]).then_some(out)
    }

    /// The positions of the operated grounding's twin: the operated positions with the one
    /// argument whose type the controller has exactly twice moved to the other of the two
    /// (`At(r, to)` ↔ `At(r, from)` for Move(r, from, to)). `None` unless exactly one argument
    /// of the group qualifies (two of the same type would make the twin ambiguous).
    pub fn twin_positions(&self, domain: &Domain, controller: usize) -> Option<Vec<usize>> {
        let args = &domain.controllers[controller].args;
        let pos = self.positions(domain, controller)?;
        let of_type =
            |t: TypeId| -> Vec<usize> { (0..args.len()).filter(|&i| args[i].1 == t).collect() };
        let movable: Vec<usize> = (0..self.types.len())
            .filter(|&k| of_type(self.types[k]).len() == 2)
            .collect();
        let [k] = movable.as_slice() else {
            return None;
        };
        let both = of_type(self.types[*k]);
        let mut twin = pos.clone();
        twin[*k] = if both[0] == pos[*k] { both[1] } else { both[0] };
        (twin.len() == 1 || twin[0] != twin[1]).then_some(twin)
    }

    /// The twin of the grounding a step of `controller` on `objects` operates on.
    pub fn twin(
        &self,
        domain: &Domain,
        controller: usize,
        objects: &[ObjId],
    ) -> Option<Vec<ObjId>> {
        let g: Vec<ObjId> = self
            .twin_positions(domain, controller)?
            .iter()
            .map(|&i| objects.get(i).copied())
            .collect::<Option<_>>()?;
        (g.len() == 1 || g[0] != g[1]).then_some(g)
    }
}
