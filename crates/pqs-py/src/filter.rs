//! `pqs.Filter`: perception, PP and one mode's estimator, a frame at a time.

use std::path::PathBuf;
use std::sync::Arc;

use numpy::ndarray::Array2;
use numpy::{PyArray1, PyArray2, ToPyArray};
use pqs_engine::{Estimators, Tracker};
use pqs_filter::pp::Evidence;
use pqs_filter::{FilterOptions, Mode, Observation};
use pqs_log::files::load_models;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use roc_core::{Predicate, QualitativeMap, RelationModel, SLOTS_PER_PAIR};

use crate::convert;
use crate::convert::parse_name;
use crate::errors::to_py;
use crate::map::PyMap;

/// A localiser over a map's regions: `update` with a frame's detections, `predict` between
/// frames.
#[pyclass(module = "pqs", name = "Filter")]
pub struct PyFilter {
    qmap: Arc<QualitativeMap>,
    mode: Mode,
    options: FilterOptions,
    /// Perception, PP and the one estimator of `mode`.
    estimators: Estimators,
    rules: Vec<Vec<Predicate>>,
    pp: Option<Evidence>,
    /// The mapped regions' ids as Python strings, made once (`update` returns one per call).
    ids: Vec<Py<PyString>>,
}

fn options_with(
    mode: Mode,
    relations: RelationModel,
    params: Option<&Bound<'_, PyDict>>,
) -> PyResult<FilterOptions> {
    let mut o = mode.options_for(relations);
    let Some(params) = params else {
        return Ok(o);
    };
    for (k, v) in params.iter() {
        let key: String = k.extract()?;
        // The particle tracker reads only the confusion's two parameters (without models):
        // the others would be accepted and have no effect.
        if mode.is_metric() && !matches!(key.as_str(), "p_correct" | "confusion_decay") {
            return Err(PyValueError::new_err(format!(
                "mode {} is the particle tracker: parameter {key:?} does not apply to it (it takes p_correct and confusion_decay)",
                mode.name()
            )));
        }
        match key.as_str() {
            "sigma" => o.sigma = v.extract()?,
            "second_ring" => o.second_ring = v.extract()?,
            "nominal_step" => o.nominal_step = v.extract()?,
            "recovery" => o.recovery = v.extract()?,
            "p_correct" => o.p_correct = v.extract()?,
            "confusion_decay" => o.confusion_decay = v.extract()?,
            "evidence" => o.evidence = parse_name(&v.extract::<String>()?)?,
            "motion" => o.motion = parse_name(&v.extract::<String>()?)?,
            other => {
                return Err(PyTypeError::new_err(format!(
                    "Filter() got an unexpected parameter {other:?}: use sigma, second_ring, nominal_step, recovery, p_correct, confusion_decay, evidence, motion"
                )));
            }
        }
    }
    o.check()
        .map_err(|e| PyValueError::new_err(format!("Filter(): {e}")))?;
    Ok(o)
}

impl PyFilter {
    fn id(&self, r: usize) -> String {
        self.qmap
            .regions()
            .get(r)
            .map_or_else(String::new, |r| r.id.clone())
    }

    /// The one estimator.
    fn tracker(&self) -> &Tracker {
        &self.estimators.trackers()[0]
    }

    fn region_filter(&self) -> PyResult<&pqs_filter::Filter> {
        match self.tracker() {
            Tracker::Regions(f) => Ok(f),
            Tracker::Particles(_) => Err(PyValueError::new_err(format!(
                "mode {} is the particle tracker: it has no transition or image model",
                self.mode.name()
            ))),
        }
    }

    fn observation(
        &mut self,
        detections: &Bound<'_, PyAny>,
        camera: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Observation> {
        let detections = convert::detections(self.qmap.map(), detections)?;
        if let Some(c) = camera {
            self.estimators.set_intrinsics(convert::intrinsics(c)?);
        }
        Ok(self.estimators.perceive(&detections))
    }
}

#[pymethods]
impl PyFilter {
    /// A filter of `mode` (paper/pqs, soft, odometry, recovery, learned, metric, best) over
    /// `map`'s mapped regions, from the uniform prior. `models` is a file from `pqs fit`
    /// (needed by learned, used by best); `params` override the mode's options: `sigma`,
    /// `second_ring`, `nominal_step`, `recovery`, `p_correct`, `confusion_decay`, `evidence`
    /// (argmax/soft), `motion` (nominal/odometry).
    #[new]
    #[pyo3(signature = (map, mode = "paper", models = None, **params))]
    fn new(
        py: Python<'_>,
        map: &PyMap,
        mode: &str,
        models: Option<PathBuf>,
        params: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<PyFilter> {
        let m: Mode = parse_name(mode)?;
        let options = options_with(m, map.qmap.relations(), params)?;
        let models = models
            .as_deref()
            .map(load_models)
            .transpose()
            .map_err(to_py)?;
        let qmap = Arc::clone(&map.qmap);
        let tracker = Tracker::for_mode(&qmap, m, options, models.as_ref()).map_err(to_py)?;
        let rules = qmap
            .mapped_regions()
            .iter()
            .map(|r| r.predicates())
            .collect();
        let ids = qmap
            .mapped_regions()
            .iter()
            .map(|r| PyString::new(py, &r.id).unbind())
            .collect();
        Ok(PyFilter {
            ids,
            estimators: Estimators::new(Arc::clone(&qmap), vec![tracker]),
            qmap,
            mode: m,
            options,
            rules,
            pp: None,
        })
    }

    /// The mode's name as reports give it (`pqs` for paper mode).
    #[getter]
    fn mode(&self) -> &'static str {
        self.mode.name()
    }

    /// Ids of the regions, in belief order.
    #[getter]
    fn region_ids(&self) -> Vec<String> {
        self.qmap
            .mapped_regions()
            .iter()
            .map(|r| r.id.clone())
            .collect()
    }

    /// Measurement update with one frame's detections (list of dicts, or an (n, 5)/(n, 8)
    /// array); `camera` (dict `fx, fy, cx, cy, width, height`) replaces the intrinsics from
    /// then on. Returns the most probable region's id.
    #[pyo3(signature = (detections, camera = None))]
    fn update(
        &mut self,
        py: Python<'_>,
        detections: &Bound<'_, PyAny>,
        camera: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Py<PyString>> {
        let observation = self.observation(detections, camera)?;
        let step = self.estimators.step(false, None, &observation);
        self.pp = step.evidence;
        match step.outputs.first().and_then(|&best| self.ids.get(best)) {
            Some(id) => Ok(id.clone_ref(py)),
            None => Ok(PyString::new(py, "").unbind()),
        }
    }

    /// Prediction to the next frame; `odometry` is the distance travelled since the last
    /// frame (m), or `(distance, turn)` with the heading change (rad), or None (nominal).
    #[pyo3(signature = (odometry = None))]
    fn predict(&mut self, odometry: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let motion = match odometry {
            None => None,
            Some(o) if o.is_none() => None,
            Some(o) => Some(match o.extract::<f64>() {
                Ok(d) => (d, 0.0),
                Err(_) => o.extract::<(f64, f64)>().map_err(|_| {
                    PyTypeError::new_err("odometry must be a distance or (distance, turn)")
                })?,
            }),
        };
        self.estimators.predict(motion);
        Ok(())
    }

    /// The belief over the regions (float64, sums to 1).
    #[getter]
    fn belief<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.tracker().belief().to_pyarray(py)
    }

    /// The most probable region's id.
    fn best(&self) -> String {
        self.id(self.tracker().best())
    }

    /// PP's answer at the last update (the lowest region of its tie set), or None.
    #[getter]
    fn pp(&self) -> Option<String> {
        self.pp
            .as_ref()
            .and_then(Evidence::answer)
            .map(|r| self.id(r))
    }

    /// PP's tie set at the last update (region ids; empty without evidence).
    #[getter]
    fn evidence(&self) -> Vec<String> {
        self.pp.as_ref().map_or_else(Vec::new, |e| {
            e.regions.iter().map(|&r| self.id(r)).collect()
        })
    }

    /// Back to the prior; perception forgets its total-occlusion memory.
    fn reset(&mut self) {
        self.estimators.reset();
        self.pp = None;
    }

    /// The transition matrix of one nominal step (row i: from region i), for a filter over
    /// regions.
    fn transition_matrix<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let f = self.region_filter()?;
        let rows = f.transitions().dense(self.options.nominal_step);
        PyArray2::from_vec2(py, &rows).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// The image model: row e is P(E = e | S = i) over the regions i, for a filter over
    /// regions (a tie set's likelihood is the mean of its rows).
    fn image_model<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let f = self.region_filter()?;
        let rows: Vec<Vec<f64>> = (0..f.belief().len())
            .map(|e| f.evidence_likelihood(&[e]))
            .collect();
        PyArray2::from_vec2(py, &rows).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// The regions' rules as codes, an (N, 3·pairs) int16 array: slot 3p is pair p's
    /// occlusion relation, 3p+1 its Left/Right, 3p+2 its Closer/Further; -1 where the rule
    /// states nothing.
    fn rule_codes<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i16>> {
        let slots = SLOTS_PER_PAIR * self.qmap.map().pairs().len();
        let mut a = Array2::from_elem((self.rules.len(), slots), -1i16);
        for (i, rule) in self.rules.iter().enumerate() {
            for p in rule {
                let (s, c) = p.slot_code();
                a[[i, s]] = c;
            }
        }
        a.to_pyarray(py)
    }

    /// Perception alone: the relations one frame's detections show, coded as in
    /// `rule_codes` (-2 where the frame cannot tell). Advances this filter's perception
    /// memory but not its belief.
    #[pyo3(signature = (detections, camera = None))]
    fn perceive<'py>(
        &mut self,
        py: Python<'py>,
        detections: &Bound<'_, PyAny>,
        camera: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<i16>>> {
        let codes = self.observation(detections, camera)?.slot_codes();
        Ok(PyArray1::from_vec(py, codes))
    }

    fn __repr__(&self) -> String {
        format!(
            "Filter(mode={:?}, regions={}, best={:?})",
            self.mode.name(),
            self.tracker().belief().len(),
            self.best()
        )
    }
}
