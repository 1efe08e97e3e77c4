//! Saving and loading models: a versioned, human-readable RON document.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::error::LwprError;
use super::model::{Lwpr, SubModel};
use super::params::Params;
use super::rf::ReceptiveField;

/// Version of the model file format written by [`Lwpr::save`].
pub const FORMAT_VERSION: u32 = 1;

const FORMAT_NAME: &str = "labyrinth-lwpr";

/// A model as plain data, as written to files (other documents can embed it).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ModelFile {
    format: String,
    version: u32,
    params: Params,
    n_data: u64,
    mean_x: Vec<f64>,
    var_x: Vec<f64>,
    outputs: Vec<SubModel>,
}

impl Lwpr {
    /// The model as plain data.
    pub fn to_document(&self) -> ModelFile {
        ModelFile {
            format: FORMAT_NAME.into(),
            version: FORMAT_VERSION,
            params: self.params.clone(),
            n_data: self.n_data,
            mean_x: self.mean_x.clone(),
            var_x: self.var_x.clone(),
            outputs: self.subs.clone(),
        }
    }

    /// The model from plain data, checking its format, version and shapes.
    pub fn from_document(file: ModelFile) -> Result<Lwpr, LwprError> {
        if file.format != FORMAT_NAME {
            return Err(LwprError::Format(format!(
                "not an LWPR model (format {:?})",
                file.format
            )));
        }
        if file.version != FORMAT_VERSION {
            return Err(LwprError::Format(format!(
                "format version {} is not supported (this build reads {FORMAT_VERSION})",
                file.version
            )));
        }
        check_shapes(&file)?;
        check_values(&file)?;
        Lwpr::from_parts(
            file.params,
            file.n_data,
            file.mean_x,
            file.var_x,
            file.outputs,
        )
    }

    /// The model as a RON document (floats written so that they read back bit for bit).
    pub fn to_ron(&self) -> Result<String, LwprError> {
        let config = ron::ser::PrettyConfig::new().depth_limit(3);
        ron::ser::to_string_pretty(&self.to_document(), config)
            .map_err(|e| LwprError::Format(e.to_string()))
    }

    /// Reads a document written by [`Lwpr::to_ron`], checking its format, version and shapes.
    pub fn from_ron(text: &str) -> Result<Lwpr, LwprError> {
        let file: ModelFile = ron::from_str(text).map_err(|e| {
            LwprError::Format(format!(
                "line {}, column {}: {}",
                e.span.start.line, e.span.start.col, e.code
            ))
        })?;
        Lwpr::from_document(file)
    }

    pub fn save(&self, path: &Path) -> Result<(), LwprError> {
        let text = self.to_ron()?;
        // Whole or not at all: a crash mid-save keeps the old model.
        crate::ron_file::write_atomic(path, text.as_bytes())
            .map_err(|e| LwprError::Format(format!("{}: {e}", path.display())))
    }

    pub fn load(path: &Path) -> Result<Lwpr, LwprError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| LwprError::Format(format!("{}: {e}", path.display())))?;
        Self::from_ron(&text).map_err(|e| match e {
            LwprError::Format(m) => LwprError::Format(format!("{}: {m}", path.display())),
            other => other,
        })
    }
}

fn check_shapes(file: &ModelFile) -> Result<(), LwprError> {
    let p = &file.params;
    let (n, m) = (p.n_in, p.n_out);
    let bad = |what: String| Err(LwprError::Format(what));
    if n == 0 || m == 0 {
        return bad("n_in and n_out must be positive".into());
    }
    for (name, len, want) in [
        ("init_d", p.init_d.len(), n * n),
        ("init_m", p.init_m.len(), n * n),
        ("init_alpha", p.init_alpha.len(), n * n),
        ("norm_in", p.norm_in.len(), n),
        ("norm_out", p.norm_out.len(), m),
        ("mean_x", file.mean_x.len(), n),
        ("var_x", file.var_x.len(), n),
        ("outputs", file.outputs.len(), m),
    ] {
        if len != want {
            return bad(format!("{name} has {len} values, expected {want}"));
        }
    }
    for (dim, sub) in file.outputs.iter().enumerate() {
        for (k, rf) in sub.rfs.iter().enumerate() {
            let r = rf.n_reg;
            let ok = r >= 1
                && r <= n
                && [rf.c.len(), rf.mean_x.len(), rf.var_x.len()]
                    .iter()
                    .all(|&l| l == n)
                && [
                    rf.d.len(),
                    rf.m.len(),
                    rf.alpha.len(),
                    rf.b.len(),
                    rf.h.len(),
                ]
                .iter()
                .all(|&l| l == n * n)
                && [
                    &rf.beta,
                    &rf.ss_s2,
                    &rf.ss_yres,
                    &rf.h_proj,
                    &rf.r,
                    &rf.sum_w,
                    &rf.sum_e_cv2,
                    &rf.n_data,
                    &rf.lambda,
                    &rf.s,
                ]
                .iter()
                .all(|v| v.len() == r)
                && [&rf.sxres_yres, &rf.ssxres, &rf.u, &rf.p]
                    .iter()
                    .all(|v| v.len() == n * r);
            if !ok {
                return bad(format!(
                    "output {dim}, receptive field {k}: arrays do not fit n_in = {n}, n_reg = {r}"
                ));
            }
        }
    }
    Ok(())
}

/// Every number usable: finite everywhere, and where the algorithm needs it positive (the
/// metrics' diagonals, the normalisations, the sample counts) or a forgetting factor in (0, 1].
/// A model with a NaN or an infinity would feed it to the controller; it is refused instead,
/// naming the field.
fn check_values(file: &ModelFile) -> Result<(), LwprError> {
    let p = &file.params;
    let n = p.n_in;
    let bad = |what: String| Err(LwprError::Format(what));
    let finite = |name: &str, v: &[f64]| -> Result<(), LwprError> {
        match v.iter().position(|x| !x.is_finite()) {
            Some(i) => bad(format!("{name}[{i}] is {}, not a finite number", v[i])),
            None => Ok(()),
        }
    };
    let scalars = [
        ("meta_rate", p.meta_rate),
        ("penalty", p.penalty),
        ("w_gen", p.w_gen),
        ("w_prune", p.w_prune),
        ("init_lambda", p.init_lambda),
        ("final_lambda", p.final_lambda),
        ("tau_lambda", p.tau_lambda),
        ("init_S2", p.init_s2),
        ("add_threshold", p.add_threshold),
    ];
    for (name, v) in scalars {
        finite(name, &[v])?;
    }
    for (name, v) in [
        ("init_D", &p.init_d),
        ("init_M", &p.init_m),
        ("init_alpha", &p.init_alpha),
        ("norm_in", &p.norm_in),
        ("norm_out", &p.norm_out),
        ("mean_x", &file.mean_x),
        ("var_x", &file.var_x),
    ] {
        finite(name, v)?;
    }
    if let Some(k) = p.extrapolation_sd.filter(|k| !(k.is_finite() && *k > 0.0)) {
        return bad(format!(
            "extrapolation_sd is {k}, must be a positive number"
        ));
    }
    let bounds = &p.extrapolation_sd_in;
    if !(bounds.is_empty() || bounds.len() == p.n_in) {
        return bad(format!(
            "extrapolation_sd_in has {} entries, must be none or one per input ({})",
            bounds.len(),
            p.n_in
        ));
    }
    if let Some(i) = bounds.iter().position(|k| !(k.is_finite() && *k > 0.0)) {
        return bad(format!(
            "extrapolation_sd_in[{i}] is {}, must be a positive number",
            bounds[i]
        ));
    }
    for (name, v) in [("norm_in", &p.norm_in), ("norm_out", &p.norm_out)] {
        if let Some(i) = v.iter().position(|x| *x <= 0.0) {
            return bad(format!("{name}[{i}] is {}, must be positive", v[i]));
        }
    }
    for (dim, sub) in file.outputs.iter().enumerate() {
        for (k, rf) in sub.rfs.iter().enumerate() {
            check_field(rf, n, |field| {
                format!("output {dim}, receptive field {k}, {field}")
            })?;
        }
    }
    Ok(())
}

/// One receptive field's numbers usable (see [`check_values`]); `at` names a field of it.
fn check_field(
    rf: &ReceptiveField,
    n: usize,
    at: impl Fn(&str) -> String,
) -> Result<(), LwprError> {
    let bad = |what: String| Err(LwprError::Format(what));
    let arrays: [(&str, &Vec<f64>); 23] = [
        ("c", &rf.c),
        ("D", &rf.d),
        ("M", &rf.m),
        ("alpha", &rf.alpha),
        ("b", &rf.b),
        ("h", &rf.h),
        ("mean_x", &rf.mean_x),
        ("var_x", &rf.var_x),
        ("beta", &rf.beta),
        ("SSs2", &rf.ss_s2),
        ("SSYres", &rf.ss_yres),
        ("H", &rf.h_proj),
        ("r", &rf.r),
        ("sum_w", &rf.sum_w),
        ("sum_e_cv2", &rf.sum_e_cv2),
        ("n_data", &rf.n_data),
        ("lambda", &rf.lambda),
        ("s", &rf.s),
        ("SXresYres", &rf.sxres_yres),
        ("SSXres", &rf.ssxres),
        ("U", &rf.u),
        ("P", &rf.p),
        (
            "beta0/sum_e2/SSp/w",
            &vec![rf.beta0, rf.sum_e2, rf.ssp, rf.w],
        ),
    ];
    for (name, v) in arrays {
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return bad(format!(
                "{}[{i}] is {}, not a finite number",
                at(name),
                v[i]
            ));
        }
    }
    for i in 0..n {
        let d = rf.d[i + i * n];
        if d <= 0.0 {
            return bad(format!(
                "{}: diagonal entry {i} is {d}; a distance metric is positive definite",
                at("D")
            ));
        }
    }
    if let Some(i) = rf.n_data.iter().position(|x| *x < 0.0) {
        return bad(format!(
            "{}[{i}] is {}, a count",
            at("n_data"),
            rf.n_data[i]
        ));
    }
    if let Some(i) = rf.lambda.iter().position(|l| !(*l > 0.0 && *l <= 1.0)) {
        return bad(format!(
            "{}[{i}] is {}, a forgetting factor in (0, 1]",
            at("lambda"),
            rf.lambda[i]
        ));
    }
    if let Some(i) = rf.var_x.iter().position(|x| *x < 0.0) {
        return bad(format!(
            "{}[{i}] is {}, a variance",
            at("var_x"),
            rf.var_x[i]
        ));
    }
    if rf.trustworthy && rf.n_data[0] <= 2.0 * n as f64 {
        return bad(format!(
            "{}: trustworthy with n_data {} (it becomes so past {})",
            at("trustworthy"),
            rf.n_data[0],
            2 * n
        ));
    }
    Ok(())
}
