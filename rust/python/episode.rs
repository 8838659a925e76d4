//! Bindings of `crate::episode::recorder`: `Episode`, a recorded episode.

use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use pyo3::IntoPyObjectExt;

use super::convert;
use super::error::{self, IntoPy};
use super::scenario::Scenario;
use crate::episode::{self, EndReason};
use crate::plant::{BodyKind, BodyPose};
use crate::Error;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Episode>()?;
    Ok(())
}

/// A recorded episode: row k is control step k at ``time[k] = k·dt``. Arrays
/// (float64 unless said, read-only): ``time`` (s), ``cart_position`` (m),
/// ``cart_velocity`` (m/s), ``angle`` (rad), ``angular_velocity`` (rad/s),
/// ``observed_angle`` (the sensor's φ), ``force`` (N, held over [t_k, t_k + dt)),
/// ``angle_estimate`` and ``force_estimate`` (the pf law's filter's φ̂ and f̂; NaN
/// without it), ``measured_position`` (the position sensor's p̃, m; with
/// ``observed_angle`` the measurement ``y``, also as ``measurement`` (T, 2)),
/// ``estimated_cart_position``, ``estimated_cart_velocity``, ``estimated_angle``
/// and ``estimated_angular_velocity`` (the estimator's x̂, also as
/// ``state_estimate`` (T, 4); NaN without an estimator), ``estimator_ess`` (NaN
/// without particles), ``debris_penetration`` (m, the cart's deepest overlap with a piece
/// at the end of any rapier substep of the step; 0 without debris), and the
/// int64 counts ``debris_contacts`` (cart-debris pairs in contact),
/// ``debris_crossings`` (the skids' crossings of pieces within their reach) and
/// ``debris_tunnelled`` (those crossings without a contact, speculative ones
/// included: pieces that passed through a skid, a lower bound). The
/// last row is the state the episode ended in; its force and estimates are NaN.
/// ``end_reason`` is one of ``END_REASONS``; ``fallen`` and ``fall_time`` (s,
/// None unless fallen) follow from it. ``scenario`` is the configuration that
/// produced it.
///
/// With ``Scenario(pose_every=n)``, frames for drawing: ``pose_time`` (F,) and
/// ``poses`` (F, B, 5), each body's ``[x, y, angle, half_width, half_height]``
/// (m, m, rad counter-clockwise, m, m; the ground's top is y = 0), bodies in the
/// order of ``body_kinds`` (cart, pole, then debris). Both are None without frames.
///
/// ``to_dict()`` gives every array and scalar; episodes pickle (to ship them
/// between processes) and compare by value.
#[pyclass(module = "pfpendulum._core", frozen)]
pub struct Episode {
    /// The core's recording: the only copy of the data.
    inner: episode::Episode,
    #[pyo3(get)]
    scenario: Py<Scenario>,
}

impl Episode {
    pub(super) fn new(py: Python<'_>, e: episode::Episode, scenario: Scenario) -> PyResult<Self> {
        Ok(Self {
            inner: e,
            scenario: Py::new(py, scenario)?,
        })
    }

    /// Count array `i` of `COUNT_ARRAYS` as int64 (the core counts in u32): a copy.
    fn count_array<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyArray1<i64>>> {
        let name = episode::Episode::COUNT_ARRAYS[i];
        let c = self.inner.count_arrays()[i];
        let mut v = convert::try_with_capacity(name, c.len())?;
        v.extend(c.iter().map(|&x| i64::from(x)));
        let array = v.into_pyarray(py);
        convert::set_read_only(&array);
        Ok(array)
    }

    fn end_reason(&self) -> &'static str {
        self.inner.end_reason.map_or("duration", |r| r.name())
    }

    fn body_kinds(&self) -> Vec<&'static str> {
        let bodies = self.inner.bodies_per_frame();
        self.inner.poses[..bodies]
            .iter()
            .map(|b| b.kind.name())
            .collect()
    }
}

/// A read-only float64 array over the memory of `data`, which `owner`'s core
/// value holds: no copy. The array keeps `owner` alive.
fn view<'py>(owner: &Bound<'py, Episode>, data: &[f64]) -> Bound<'py, PyArray1<f64>> {
    let data = numpy::ndarray::ArrayView1::from(data);
    // SAFETY: the data belongs to `owner.get().inner`, which a frozen class
    // never changes or moves while `owner` lives, and the array holds `owner`.
    let array = unsafe { PyArray1::borrow_from_array(&data, owner.clone().into_any()) };
    convert::set_read_only(&array);
    array
}

/// The arrays `cols` (each of one length) as the columns of a read-only
/// (T, len(cols)) array, copied.
fn columns<'py>(
    py: Python<'py>,
    name: &str,
    cols: &[&Vec<f64>],
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows = cols.first().map_or(0, |c| c.len());
    let mut flat = convert::try_with_capacity(name, rows * cols.len())?;
    for k in 0..rows {
        flat.extend(cols.iter().map(|c| c[k]));
    }
    let array = numpy::ndarray::Array2::from_shape_vec((rows, cols.len()), flat)
        .map_err(|e| error::value_error(format!("{name}: {e}")))?
        .into_pyarray(py);
    convert::set_read_only(&array);
    Ok(array)
}

/// The float array `name` of the core value (one of `FLOAT_ARRAYS`).
fn float_array<'py>(owner: &Bound<'py, Episode>, i: usize) -> Bound<'py, PyArray1<f64>> {
    view(owner, owner.get().inner.float_arrays()[i])
}

/// The float64 array of `d[key]`, copied.
fn stored_floats(d: &Bound<'_, PyDict>, key: &str) -> PyResult<Vec<f64>> {
    convert::vec1(key, &item(d, key)?)
}

fn item<'py>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<Bound<'py, PyAny>> {
    d.get_item(key)?
        .ok_or_else(|| error::value_error(format!("state: missing {key:?}")))
}

/// The frames of `d` (pose_time, poses, body_kinds) as the core's poses.
fn stored_poses(d: &Bound<'_, PyDict>) -> PyResult<(Vec<f64>, Vec<BodyPose>)> {
    match (item(d, "pose_time")?.is_none(), item(d, "poses")?.is_none()) {
        (true, true) => Ok((Vec::new(), Vec::new())),
        (false, false) => {
            let pose_time = stored_floats(d, "pose_time")?;
            let (flat, rows, cols) = convert::rows2(
                "poses",
                &item(d, "poses")?.call_method1("reshape", ((-1, 5),))?,
            )?;
            let kinds: Vec<String> = item(d, "body_kinds")?
                .extract()
                .map_err(|_| error::type_error("body_kinds: must be a sequence of str"))?;
            let kinds = kinds
                .iter()
                .map(|k| BodyKind::parse_named("body_kinds", k))
                .collect::<Result<Vec<_>, Error>>()
                .py()?;
            if cols != 5 || kinds.is_empty() || rows != pose_time.len() * kinds.len() {
                return Err(error::value_error(
                    "poses: expected shape (len(pose_time), len(body_kinds), 5)",
                ));
            }
            let poses = flat
                .chunks_exact(5)
                .zip(kinds.iter().cycle())
                .map(|(v, &kind)| BodyPose {
                    kind,
                    x: v[0],
                    y: v[1],
                    angle: v[2],
                    half_width: v[3],
                    half_height: v[4],
                })
                .collect();
            Ok((pose_time, poses))
        }
        _ => Err(error::value_error(
            "poses: give both pose_time and poses, or neither",
        )),
    }
}

#[pymethods]
impl Episode {
    fn __len__(&self) -> usize {
        self.inner.len()
    }

    // The float arrays: views at their index in `episode::Episode::FLOAT_ARRAYS`
    // (tests/test_scenario.py checks each against the array to_dict names).
    #[getter]
    fn time<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArray1<f64>> {
        float_array(slf, 0)
    }

    #[getter]
    fn cart_position<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArray1<f64>> {
        float_array(slf, 1)
    }

    #[getter]
    fn cart_velocity<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArray1<f64>> {
        float_array(slf, 2)
    }

    #[getter]
    fn angle<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArray1<f64>> {
        float_array(slf, 3)
    }

    #[getter]
    fn angular_velocity<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArray1<f64>> {
        float_array(slf, 4)
    }

    #[getter]
    fn observed_angle<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArray1<f64>> {
        float_array(slf, 5)
    }

    #[getter]
    fn force<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArray1<f64>> {
        float_array(slf, 6)
    }

    #[getter]
    fn angle_estimate<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArray1<f64>> {
        float_array(slf, 7)
    }

    #[getter]
    fn force_estimate<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArray1<f64>> {
        float_array(slf, 8)
    }

    #[getter]
    fn debris_penetration<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArray1<f64>> {
        float_array(slf, 9)
    }

    #[getter]
    fn measured_position<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArray1<f64>> {
        float_array(slf, 10)
    }

    #[getter]
    fn estimated_cart_position<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArray1<f64>> {
        float_array(slf, 11)
    }

    #[getter]
    fn estimated_cart_velocity<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArray1<f64>> {
        float_array(slf, 12)
    }

    #[getter]
    fn estimated_angle<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArray1<f64>> {
        float_array(slf, 13)
    }

    #[getter]
    fn estimated_angular_velocity<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArray1<f64>> {
        float_array(slf, 14)
    }

    #[getter]
    fn estimator_ess<'py>(slf: &Bound<'py, Self>) -> Bound<'py, PyArray1<f64>> {
        float_array(slf, 15)
    }

    /// The measurements ``[p̃, φ̃]`` at every row, shape (T, 2): a copy of
    /// ``measured_position`` and ``observed_angle`` side by side.
    #[getter]
    fn measurement<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let e = &self.inner;
        columns(
            py,
            "measurement",
            &[&e.measured_position, &e.observed_angle],
        )
    }

    /// The estimator's ``x̂ = [p̂, ṗ̂, φ̂, φ̇̂]`` at every row, shape (T, 4): a
    /// copy of the four ``estimated_*`` arrays side by side (NaN without an
    /// estimator).
    #[getter]
    fn state_estimate<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let e = &self.inner;
        columns(
            py,
            "state_estimate",
            &[
                &e.estimated_cart_position,
                &e.estimated_cart_velocity,
                &e.estimated_angle,
                &e.estimated_angular_velocity,
            ],
        )
    }

    #[getter]
    fn debris_contacts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<i64>>> {
        self.count_array(py, 0)
    }

    #[getter]
    fn debris_crossings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<i64>>> {
        self.count_array(py, 1)
    }

    #[getter]
    fn debris_tunnelled<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<i64>>> {
        self.count_array(py, 2)
    }

    #[getter]
    fn fallen(&self) -> bool {
        self.inner.fallen()
    }

    #[getter]
    fn fall_time(&self) -> Option<f64> {
        self.inner.fall_time()
    }

    #[getter(end_reason)]
    fn end_reason_py(&self) -> &'static str {
        self.end_reason()
    }

    #[getter]
    fn pose_time<'py>(slf: &Bound<'py, Self>) -> Option<Bound<'py, PyArray1<f64>>> {
        let e = &slf.get().inner;
        (!e.pose_time.is_empty()).then(|| view(slf, &e.pose_time))
    }

    /// (F, B, 5): a copy, since the core holds a pose as a struct.
    #[getter]
    fn poses<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray3<f64>>>> {
        let e = &self.inner;
        let frames = e.pose_time.len();
        if frames == 0 {
            return Ok(None);
        }
        let mut flat = convert::try_with_capacity("poses", 5 * e.poses.len())?;
        flat.extend(
            e.poses
                .iter()
                .flat_map(|b| [b.x, b.y, b.angle, b.half_width, b.half_height]),
        );
        let array = flat
            .into_pyarray(py)
            .reshape([frames, e.bodies_per_frame(), 5])?;
        convert::set_read_only(&array);
        Ok(Some(array))
    }

    #[getter(body_kinds)]
    fn body_kinds_py(&self) -> Vec<&'static str> {
        self.body_kinds()
    }

    /// The distance the cart travelled, m: the sum of |Δp| over the rows (a
    /// path length sampled every dt).
    #[getter]
    fn distance_travelled(&self) -> f64 {
        self.inner.distance_travelled()
    }

    /// The largest |ṗ| over the rows, m/s.
    #[getter]
    fn max_speed(&self) -> f64 {
        self.inner.max_speed()
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let fall = self.inner.fall_time().into_py_any(py)?;
        Ok(format!(
            "Episode(steps={}, end_reason={}, fall_time={})",
            self.inner.len(),
            self.end_reason().into_py_any(py)?.bind(py).repr()?,
            fall.bind(py).repr()?
        ))
    }

    /// Every array (numpy, read-only) and scalar of the episode, and its
    /// ``scenario`` (a Scenario): what ``pickle`` ships.
    fn to_dict<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        let py = slf.py();
        let e = slf.get();
        let d = PyDict::new(py);
        for (i, name) in episode::Episode::FLOAT_ARRAYS.iter().enumerate() {
            d.set_item(name, float_array(slf, i))?;
        }
        for (i, name) in episode::Episode::COUNT_ARRAYS.iter().enumerate() {
            d.set_item(name, e.count_array(py, i)?)?;
        }
        d.set_item("end_reason", e.end_reason())?;
        d.set_item("fallen", e.fallen())?;
        d.set_item("fall_time", e.fall_time())?;
        d.set_item("scenario", e.scenario.clone_ref(py))?;
        d.set_item("pose_time", Self::pose_time(slf))?;
        d.set_item("poses", e.poses(py)?)?;
        d.set_item("body_kinds", e.body_kinds())?;
        Ok(d)
    }

    /// An Episode from ``to_dict()``'s output (what unpickling calls). Every
    /// array is checked and copied into a core value, which checks that the
    /// rows and frames agree (``fallen`` and ``fall_time`` follow from
    /// ``end_reason`` and ``time``).
    #[staticmethod]
    fn _from_dict(py: Python<'_>, state: &Bound<'_, PyAny>) -> PyResult<Self> {
        let d = state.cast::<PyDict>().map_err(|_| {
            error::type_error(format!(
                "state: must be a dict, got {}",
                convert::type_name(state)
            ))
        })?;
        let scenario = item(d, "scenario")?
            .cast::<Scenario>()
            .map_err(|_| error::type_error("scenario: must be a Scenario"))?
            .get()
            .clone();
        let mut e = episode::Episode::default();
        for (name, array) in episode::Episode::FLOAT_ARRAYS
            .iter()
            .zip(e.float_arrays_mut())
        {
            *array = stored_floats(d, name)?;
        }
        for (name, array) in episode::Episode::COUNT_ARRAYS
            .iter()
            .zip(e.count_arrays_mut())
        {
            let counts: Vec<i64> = item(d, name)?
                .extract()
                .map_err(|_| error::type_error(format!("{name}: must be a sequence of ints")))?;
            *array = counts
                .into_iter()
                .map(u32::try_from)
                .collect::<Result<_, _>>()
                .map_err(|_| error::value_error(format!("{name}: must lie in [0, 2**32)")))?;
        }
        e.end_reason = Some(
            EndReason::parse_named(
                "end_reason",
                &convert::text("end_reason", &item(d, "end_reason")?)?,
            )
            .py()?,
        );
        (e.pose_time, e.poses) = stored_poses(d)?;
        e.validate().py()?;
        Self::new(py, e, scenario)
    }

    /// Pickles as ``Episode._from_dict(self.to_dict())``.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyDict>,))> {
        let from_dict = slf.get_type().getattr("_from_dict")?;
        Ok((from_dict, (Self::to_dict(slf)?,)))
    }

    /// Episodes are equal when their scenarios are and their recordings are
    /// the same bit for bit: the core's equality, under which NaN equals NaN
    /// (every last row has a NaN force) and 0.0 differs from -0.0.
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        let Ok(other) = other.cast::<Episode>() else {
            return false;
        };
        let other = other.get();
        self.scenario.get().inner == other.scenario.get().inner && self.inner == other.inner
    }
}
