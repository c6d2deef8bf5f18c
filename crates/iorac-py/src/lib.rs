//! The Python package `iorac` (module `iorac._iorac`, re-exported by `iorac/__init__.py`):
//! models and their dynamics, closed-chain reduction, the plant view, scenarios, the controller, the
//! simulated plant and scenario runs, with numpy arrays in and out and the library's errors
//! as `iorac.IoracError`.

mod arrays;
mod control;
mod error;
mod model;
mod plant_view;

use pyo3::prelude::*;

/// The compiled part of the iorac package.
#[pymodule]
fn _iorac(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("IoracError", m.py().get_type::<error::IoracError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<model::PyModel>()?;
    m.add_class::<control::PyScenario>()?;
    m.add_class::<control::PyController>()?;
    m.add_class::<control::PyControlOutput>()?;
    m.add_class::<control::PyPlant>()?;
    m.add_class::<plant_view::PyPlantView>()?;
    m.add_function(wrap_pyfunction!(control::run_scenario, m)?)?;
    Ok(())
}
