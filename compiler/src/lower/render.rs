//! The `render` block: how `ivntr plan --render` draws the domain's states. The renderer
//! knows no spec's conventions; what is a legged robot, a platform, a finished or a held
//! object, or an allowed region is declared here and checked against the spec's types,
//! features and constants.

use super::{Lowerer, codes};
use crate::diagnostic::did_you_mean;
use crate::ir::RENDER_KEYS;
use crate::types::FeatureKind;
use crate::value::Value;
use ivntr_grammar::ast;

impl Lowerer<'_> {
    /// A `render` block: types for `legged` and `platform`, a positive size, feature names for
    /// `done` and `held`, `vec[8]` constants for `regions`, a type with a cloud for `side`.
    pub(super) fn render_settings(&mut self, s: &ast::Settings) {
        for e in self.unique_entries(s) {
            let names: Vec<String> = match &e.value {
                ast::SettingValue::Name(n) => vec![n.clone()],
                ast::SettingValue::Names(v) => v.clone(),
                _ => Vec::new(),
            };
            match e.key.name.as_str() {
                key @ ("legged" | "platform") => {
                    let Some((t, name)) = self.one_type(e, key, &names) else {
                        continue;
                    };
                    let poses = self.domain.types[t]
                        .features
                        .iter()
                        .filter(|f| matches!(f.kind, FeatureKind::Pose2 | FeatureKind::Pose3))
                        .count();
                    if poses == 0 {
                        self.invalid(
                            e,
                            format!("type `{name}` has no pose feature to draw it at"),
                        );
                        continue;
                    }
                    if key == "legged" {
                        self.domain.render.legged = Some(t);
                    } else {
                        self.domain.render.platform = Some(t);
                    }
                }
                "side" => {
                    let Some((t, name)) = self.one_type(e, "side", &names) else {
                        continue;
                    };
                    let clouds = self.domain.types[t]
                        .features
                        .iter()
                        .any(|f| matches!(f.kind, FeatureKind::Cloud(_)));
                    if !clouds {
                        self.invalid(
                            e,
                            format!("type `{name}` has no cloud feature to draw from the side"),
                        );
                        continue;
                    }
                    self.domain.render.side = Some(t);
                }
                "platform_size" => {
                    let size = match &e.value {
                        ast::SettingValue::Number(x) => Some(*x),
                        ast::SettingValue::Name(n) => self.number_constant(n),
                        _ => None,
                    };
                    match size {
                        Some(x) if x > 0.0 && x.is_finite() => self.domain.render.platform_size = x,
                        _ => self.invalid(
                            e,
                            "`platform_size` must be a positive number or a constant holding one",
                        ),
                    }
                }
                key @ ("done" | "held") => {
                    if names.is_empty() {
                        self.invalid(e, format!("`{key}` must name features, `[a, b]`"));
                        continue;
                    }
                    let mut ok = Vec::new();
                    for n in names {
                        let found = self.domain.types.iter().any(|t| t.feature(&n).is_some());
                        if found {
                            ok.push(n);
                        } else {
                            self.invalid(e, format!("`{key}`: no type has a feature `{n}`"));
                        }
                    }
                    if key == "done" {
                        self.domain.render.done = ok;
                    } else {
                        self.domain.render.held = ok;
                    }
                }
                "regions" => {
                    if names.is_empty() {
                        self.invalid(e, "`regions` must name constants, `[A, B]`");
                        continue;
                    }
                    let mut regions = Vec::new();
                    for n in names {
                        match self.corners(&n) {
                            Some(c) => regions.push(c),
                            None => self.invalid(
                                e,
                                format!(
                                    "`regions`: `{n}` is not a constant of four corners `[x0, y0, ..., x3, y3]`"
                                ),
                            ),
                        }
                    }
                    self.domain.render.regions = regions;
                }
                _ => self.unknown_setting("render", &e.key, RENDER_KEYS),
            }
        }
    }

    /// The one declared type a key names, with its name; a diagnostic otherwise.
    fn one_type<'n>(
        &mut self,
        e: &ast::Setting,
        key: &str,
        names: &'n [String],
    ) -> Option<(usize, &'n str)> {
        let [name] = names else {
            self.invalid(e, format!("`{key}` must name one type"));
            return None;
        };
        let Some(t) = self.domain.type_id(name) else {
            let help = did_you_mean(name, self.domain.types.iter().map(|t| t.name.as_str()));
            let d = self.error(
                codes::SETTING,
                format!("`{key}`: no type `{name}`"),
                e.value_span,
                "not a declared type",
            );
            d.help = help;
            return None;
        };
        Some((t, name.as_str()))
    }

    fn invalid(&mut self, e: &ast::Setting, message: impl Into<String>) {
        self.error(codes::SETTING, message, e.value_span, "invalid value");
    }

    /// The value of constant `name` when it is a number.
    fn number_constant(&self, name: &str) -> Option<f64> {
        self.domain.constants.iter().find_map(|(n, v)| match v {
            Value::Num(x) if n == name => Some(*x),
            _ => None,
        })
    }

    /// The four corners of constant `name`, counter-clockwise about their centre, when it is a
    /// `vec[8]` of finite numbers.
    fn corners(&self, name: &str) -> Option<[[f64; 2]; 4]> {
        let c = self.domain.constants.iter().find_map(|(n, v)| match v {
            Value::Vec(c) if n == name && c.len() == 8 && c.iter().all(|x| x.is_finite()) => {
                Some(c.clone())
            }
            _ => None,
        })?;
        let mut pts = [[0.0; 2]; 4];
        for (p, xy) in pts.iter_mut().zip(c.chunks_exact(2)) {
            *p = [xy[0], xy[1]];
        }
        crate::robot::counter_clockwise(&mut pts);
        Some(pts)
    }
}
