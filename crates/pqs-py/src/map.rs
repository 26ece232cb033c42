//! `pqs.Map` and `pqs.Region`.

use std::path::PathBuf;
use std::sync::Arc;

use nalgebra::{Isometry2, Point2, Vector2};
use numpy::ndarray::Array2;
use numpy::{PyArray2, PyReadonlyArray2, ToPyArray};
use pqs_report::map_svg::{RenderOptions, map_svg};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use roc_core::camera::{Intrinsics, modal_boxes, world_from_camera};
use roc_core::info::{MapInfo, PointLocation, PointView};
use roc_core::{DeriveOptions, Location, Map, QualitativeMap, RelationModel};

use crate::convert::{json_to_py, parse_name};
use crate::errors::to_py;

/// A map of landmarks with its derived regions (`pqs map info`).
#[pyclass(module = "pqs", name = "Map", frozen)]
pub struct PyMap {
    /// The map and its regions, shared with filters made from it.
    pub qmap: Arc<QualitativeMap>,
}

/// One region of a map.
#[pyclass(module = "pqs", name = "Region", frozen, get_all)]
pub struct PyRegion {
    /// `R1`…`RN` for mapped regions, `N…` for negligible ones.
    id: String,
    /// Whether the region can hold the robot.
    mapped: bool,
    /// Area, m².
    area: f64,
    /// Centroid `(x, y)`, m.
    centroid: (f64, f64),
    /// The outer boundary, counter-clockwise, an (k, 2) float64 array.
    outline: Py<PyArray2<f64>>,
    /// The boundaries of its holes (footprints, regions inside it), clockwise, (k, 2) arrays.
    holes: Vec<Py<PyArray2<f64>>>,
    /// The rule's predicates as text (`PartiallyOccludesPO(g,r)`, `Left(r,g)`, …).
    rule: Vec<String>,
    /// Ids of the neighbouring regions.
    neighbours: Vec<String>,
}

#[pymethods]
impl PyRegion {
    fn __repr__(&self) -> String {
        format!(
            "Region(id={:?}, mapped={}, area={:.3}, centroid=({:.3}, {:.3}))",
            self.id, self.mapped, self.area, self.centroid.0, self.centroid.1
        )
    }
}

/// Derivation options from the keyword arguments; an unknown `relations` is a `ValueError`.
pub(crate) fn derive_options(resolution: f64, relations: Option<&str>) -> PyResult<DeriveOptions> {
    let relations = relations.map(parse_name::<RelationModel>).transpose()?;
    Ok(DeriveOptions {
        resolution,
        relations,
        ..DeriveOptions::default()
    })
}

fn derive(py: Python<'_>, map: Map, options: DeriveOptions) -> PyResult<PyMap> {
    let qmap = py
        .detach(|| QualitativeMap::derive_with(map, options))
        .map_err(to_py)?;
    Ok(PyMap {
        qmap: Arc::new(qmap),
    })
}

/// What `Map.__reduce__` returns: the constructor and its arguments (text, resolution,
/// relations).
type Reduced<'py> = (Bound<'py, PyAny>, (String, f64, &'static str));

#[pymethods]
impl PyMap {
    /// Reads a map file (TOML) and derives its regions, sampling at `resolution` m, from
    /// `relations` ("observable" or "full"; default: the map's `perception.relations`).
    #[staticmethod]
    #[pyo3(signature = (path, resolution = 0.05, relations = None))]
    fn load(
        py: Python<'_>,
        path: PathBuf,
        resolution: f64,
        relations: Option<&str>,
    ) -> PyResult<PyMap> {
        let options = derive_options(resolution, relations)?;
        let qmap = py
            .detach(|| pqs_log::files::load_qualitative_map(&path, options))
            .map_err(to_py)?;
        Ok(PyMap {
            qmap: Arc::new(qmap),
        })
    }

    /// Parses a map text (TOML) and derives its regions, sampling at `resolution` m, from
    /// `relations` ("observable" or "full"; default: the map's `perception.relations`).
    #[staticmethod]
    #[pyo3(signature = (text, resolution = 0.05, relations = None))]
    fn from_toml(
        py: Python<'_>,
        text: &str,
        resolution: f64,
        relations: Option<&str>,
    ) -> PyResult<PyMap> {
        let options = derive_options(resolution, relations)?;
        let map = Map::from_toml(text).map_err(to_py)?;
        derive(py, map, options)
    }

    /// Pickling (for `multiprocessing` and the like): the map text and how it was derived;
    /// unpickling derives it again, to the same regions.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<Reduced<'py>> {
        let from_toml = py.get_type::<PyMap>().getattr("from_toml")?;
        Ok((
            from_toml,
            (self.source(), self.resolution(), self.relations()),
        ))
    }

    /// Which relations the regions were derived from: "observable" or "full".
    #[getter]
    fn relations(&self) -> &'static str {
        self.qmap.relations().as_str()
    }

    /// The map's name.
    #[getter]
    fn name(&self) -> String {
        self.qmap.map().name.clone()
    }

    /// The TOML text the map was read from.
    #[getter]
    fn source(&self) -> String {
        self.qmap.map().source().to_owned()
    }

    /// The sampling resolution of region derivation, m.
    #[getter]
    fn resolution(&self) -> f64 {
        self.qmap.options().resolution
    }

    /// The landmarks as dicts (`id`, `name`, `color`, `centroid`, `polygon`, `area`,
    /// `height`), as `pqs map info --json` lists them.
    #[getter]
    fn landmarks<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &MapInfo::new(&self.qmap, false).landmarks)
    }

    /// Each landmark's footprint vertices, counter-clockwise, as (k, 2) float64 arrays
    /// (exact; `landmarks` rounds to micrometres as the JSON does).
    #[getter]
    fn footprints<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyArray2<f64>>>> {
        self.qmap
            .map()
            .landmarks()
            .iter()
            .map(|l| {
                let v = l.footprint.vertices();
                let flat: Vec<f64> = v.iter().flat_map(|p| [p.x, p.y]).collect();
                Array2::from_shape_vec((v.len(), 2), flat)
                    .map(|a| a.to_pyarray(py))
                    .map_err(|e| PyValueError::new_err(e.to_string()))
            })
            .collect()
    }

    /// The relations' tolerances `(angular, depth)`: radians and metres.
    #[getter]
    fn tolerances(&self) -> (f64, f64) {
        let t = self.qmap.map().tolerances;
        (t.angular, t.depth)
    }

    /// The pairs of landmarks `(i, j)`, `i < j` in map order: the order of relation codes.
    #[getter]
    fn pairs(&self) -> Vec<(usize, usize)> {
        self.qmap.map().pairs().to_vec()
    }

    /// The intrinsics of the map's camera (`fx`, `fy`, `cx`, `cy`, `width`, `height`), what
    /// perception uses until a `camera` is given.
    #[getter]
    fn intrinsics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let k = Intrinsics::from_camera(&self.qmap.map().camera);
        let d = PyDict::new(py);
        d.set_item("fx", k.fx)?;
        d.set_item("fy", k.fy)?;
        d.set_item("cx", k.cx)?;
        d.set_item("cy", k.cy)?;
        d.set_item("width", k.width)?;
        d.set_item("height", k.height)?;
        Ok(d)
    }

    /// Every region, mapped ones first (R1…RN, the order of beliefs), then negligible ones.
    #[getter]
    fn regions(&self, py: Python<'_>) -> PyResult<Vec<PyRegion>> {
        let map = self.qmap.map();
        let regions = self.qmap.regions();
        regions
            .iter()
            .map(|r| {
                let array = |points: &[nalgebra::Point2<f64>]| -> PyResult<Py<PyArray2<f64>>> {
                    let flat: Vec<f64> = points.iter().flat_map(|p| [p.x, p.y]).collect();
                    let a = Array2::from_shape_vec((points.len(), 2), flat)
                        .map_err(|e| PyValueError::new_err(e.to_string()))?;
                    Ok(a.to_pyarray(py).unbind())
                };
                Ok(PyRegion {
                    id: r.id.clone(),
                    mapped: r.mapped,
                    area: r.area,
                    centroid: (r.centroid.x, r.centroid.y),
                    outline: array(r.outline())?,
                    holes: r.holes().map(array).collect::<PyResult<_>>()?,
                    rule: r.rule(map),
                    neighbours: r
                        .neighbours
                        .iter()
                        .map(|n| regions[n.region].id.clone())
                        .collect(),
                })
            })
            .collect()
    }

    /// Ids of the mapped regions, in belief order.
    #[getter]
    fn region_ids(&self) -> Vec<String> {
        self.qmap
            .mapped_regions()
            .iter()
            .map(|r| r.id.clone())
            .collect()
    }

    /// Everything `pqs map info --json` prints, as a dict.
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &MapInfo::new(&self.qmap, true))
    }

    /// The relations of every pair seen from `(x, y)`, as `pqs map observe --json` gives
    /// them for one point.
    fn observe<'py>(&self, py: Python<'py>, x: f64, y: f64) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &PointView::at(self.qmap.map(), [x, y]))
    }

    /// The region `(x, y)` lies in, as `pqs map locate --json` gives it for one point.
    fn locate<'py>(&self, py: Python<'py>, x: f64, y: f64) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &PointLocation::at(&self.qmap, [x, y]))
    }

    /// The mapped region of each point of an (n, 2) array: its id, or None where
    /// `pqs map locate` answers null (negligible, inside a landmark, outside the bounds).
    fn locate_many(
        &self,
        py: Python<'_>,
        points: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<Vec<Option<String>>> {
        let a = points.as_array();
        if a.ncols() != 2 {
            return Err(PyValueError::new_err(format!(
                "points must have shape (n, 2), got (n, {})",
                a.ncols()
            )));
        }
        let pts: Vec<Point2<f64>> = a
            .rows()
            .into_iter()
            .map(|r| Point2::new(r[0], r[1]))
            .collect();
        let qmap = &self.qmap;
        Ok(py.detach(|| {
            pts.iter()
                .map(|&p| match qmap.locate(p) {
                    Location::Mapped(r) => Some(qmap.regions()[r].id.clone()),
                    _ => None,
                })
                .collect()
        }))
    }

    /// The map as SVG (`pqs map render`): footprints, lines of sight, regions; `scale` in
    /// pixels per metre.
    #[pyo3(signature = (scale = 60.0))]
    fn render_svg(&self, py: Python<'_>, scale: f64) -> PyResult<String> {
        if !(scale.is_finite() && scale > 0.0) {
            return Err(PyValueError::new_err(format!(
                "--scale must be a positive number of pixels per metre, got {scale}"
            )));
        }
        let qmap = &self.qmap;
        Ok(py.detach(|| {
            map_svg(
                qmap,
                RenderOptions {
                    scale,
                    ..RenderOptions::default()
                },
            )
        }))
    }

    /// What a noise-free detector on the map's camera reports with the robot at `(x, y)`
    /// heading `yaw` (radians): the visible part of each landmark in view, as detection dicts
    /// for `Filter.update`.
    fn view<'py>(&self, py: Python<'py>, x: f64, y: f64, yaw: f64) -> PyResult<Bound<'py, PyList>> {
        let map = self.qmap.map();
        let robot = Isometry2::new(Vector2::new(x, y), yaw);
        let boxes = modal_boxes(map, &world_from_camera(&robot, &map.camera), &[]);
        let out = PyList::empty(py);
        for b in boxes {
            let d = PyDict::new(py);
            d.set_item("landmark", &map.landmarks()[b.landmark].id)?;
            d.set_item("bbox", [b.u_min, b.v_min, b.u_max, b.v_max])?;
            d.set_item("center", b.center_optical)?;
            d.set_item("score", 1.0)?;
            out.append(d)?;
        }
        Ok(out)
    }

    fn __repr__(&self) -> String {
        format!(
            "Map(name={:?}, landmarks={}, mapped_regions={})",
            self.qmap.map().name,
            self.qmap.map().landmarks().len(),
            self.qmap.mapped_regions().len()
        )
    }
}
