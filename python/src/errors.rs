//! Rust errors as the Python exceptions of `lbssd._errors` (see that module for the hierarchy),
//! with the messages the `lbssd` command line prints. An interruption ([`Interrupted`] anywhere)
//! becomes `KeyboardInterrupt`.

use lbssd_geometry::eigen::EigenError;
use lbssd_geometry::geodesic::GeodesicError;
use lbssd_geometry::interrupt::Interrupted;
use lbssd_geometry::mesh::{MeshError, MeshErrorKind};
use lbssd_geometry::operators::OperatorError;
use lbssd_geometry::spectrum::ComputeError;
use lbssd_trainer::encoding::codes::CodesError;
use lbssd_trainer::learning::model::ExportError;
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError};
use pyo3::prelude::*;
use std::path::{Path, PathBuf};

/// Which exception class of `lbssd._errors`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    Array,
    Mesh,
    File,
    Model,
    Eigen,
    Codes,
    Geodesic,
    Dataset,
}

impl Kind {
    fn class_name(self) -> &'static str {
        match self {
            Kind::Array => "ArrayError",
            Kind::Mesh => "MeshError",
            Kind::File => "FileError",
            Kind::Model => "ModelError",
            Kind::Eigen => "EigenError",
            Kind::Codes => "CodesError",
            Kind::Geodesic => "GeodesicError",
            Kind::Dataset => "DatasetError",
        }
    }
}

/// An error on its way to Python: its class, message and (for files) errno and file name.
#[derive(Debug)]
pub(crate) enum Error {
    /// One of `lbssd._errors`' classes.
    Lbssd {
        kind: Kind,
        message: String,
        errno: Option<i32>,
        filename: Option<PathBuf>,
    },
    /// The job was interrupted (Ctrl-C): `KeyboardInterrupt`.
    Interrupted,
}

pub(crate) type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub(crate) fn new(kind: Kind, message: impl Into<String>) -> Error {
        Error::Lbssd {
            kind,
            message: message.into(),
            errno: None,
            filename: None,
        }
    }

    /// A [`Kind::File`] error about `path`, with the errno of `io`.
    pub(crate) fn file(message: impl Into<String>, path: &Path, io: &std::io::Error) -> Error {
        Error::Lbssd {
            kind: Kind::File,
            message: message.into(),
            errno: io.raw_os_error(),
            filename: Some(path.to_path_buf()),
        }
    }
}

impl From<Error> for PyErr {
    fn from(e: Error) -> PyErr {
        match e {
            Error::Interrupted => {
                PyKeyboardInterrupt::new_err("interrupted; no output was written")
            }
            Error::Lbssd {
                kind,
                message,
                errno,
                filename,
            } => Python::attach(|py| {
                let build = || -> PyResult<PyErr> {
                    let class = py.import("lbssd._errors")?.getattr(kind.class_name())?;
                    let value = class.call1((message.clone(),))?;
                    if let Some(errno) = errno {
                        value.setattr("errno", errno)?;
                    }
                    if let Some(f) = &filename {
                        value.setattr("filename", f.to_string_lossy().into_owned())?;
                    }
                    Ok(PyErr::from_value(value))
                };
                build().unwrap_or_else(|_| PyRuntimeError::new_err(message))
            }),
        }
    }
}

impl From<MeshError> for Error {
    fn from(e: MeshError) -> Error {
        match &e.kind {
            MeshErrorKind::Io(io) => Error::file(e.to_string(), &e.path, io),
            _ => Error::new(Kind::Mesh, e.to_string()),
        }
    }
}

impl From<OperatorError> for Error {
    fn from(e: OperatorError) -> Error {
        Error::new(Kind::Mesh, e.to_string())
    }
}

impl From<EigenError> for Error {
    fn from(e: EigenError) -> Error {
        match e {
            EigenError::Interrupted => Error::Interrupted,
            e => Error::new(Kind::Eigen, format!("eigensolver: {e}")),
        }
    }
}

impl From<ComputeError> for Error {
    fn from(e: ComputeError) -> Error {
        match e {
            ComputeError::Operators(o) => {
                Error::new(Kind::Mesh, format!("building the Laplacian: {o}"))
            }
            ComputeError::Eigen(e) => e.into(),
        }
    }
}

impl From<GeodesicError> for Error {
    fn from(e: GeodesicError) -> Error {
        match e {
            GeodesicError::Interrupted(_) => Error::Interrupted,
            GeodesicError::Operators(o) => o.into(),
            e => Error::new(Kind::Geodesic, e.to_string()),
        }
    }
}

impl From<Interrupted> for Error {
    fn from(_: Interrupted) -> Error {
        Error::Interrupted
    }
}

impl From<ExportError> for Error {
    fn from(e: ExportError) -> Error {
        match &e {
            ExportError::Io { path, source } => Error::file(e.to_string(), path, source),
            _ => Error::new(Kind::Model, e.to_string()),
        }
    }
}

impl From<CodesError> for Error {
    fn from(e: CodesError) -> Error {
        match &e {
            CodesError::Io { path, source } => Error::file(e.to_string(), path, source),
            _ => Error::new(Kind::Codes, e.to_string()),
        }
    }
}

impl From<lbssd_trainer::evaluation::collection::CollectionError> for Error {
    fn from(e: lbssd_trainer::evaluation::collection::CollectionError) -> Error {
        use lbssd_trainer::evaluation::collection::CollectionError as C;
        match &e {
            C::Io { path, source } => Error::file(e.to_string(), path, source),
            _ => Error::new(Kind::Dataset, e.to_string()),
        }
    }
}

impl From<lbssd_trainer::evaluation::collection::TemplateError> for Error {
    /// The CLI's message (`template …: …`), in the class of the underlying problem.
    fn from(e: lbssd_trainer::evaluation::collection::TemplateError) -> Error {
        use lbssd_trainer::evaluation::collection::TemplateError as T;
        let message = e.to_string();
        match &e {
            T::Mesh(m) => match &m.kind {
                MeshErrorKind::Io(io) => Error::file(message, &m.path, io),
                _ => Error::new(Kind::Mesh, message),
            },
            T::Compute {
                source: ComputeError::Eigen(EigenError::Interrupted),
                ..
            } => Error::Interrupted,
            T::Compute {
                source: ComputeError::Eigen(_),
                ..
            } => Error::new(Kind::Eigen, message),
            T::Spectrum { .. } => Error::new(Kind::Array, message),
            T::Codes { .. } => Error::new(Kind::Codes, message),
            T::Compute { .. } | T::Map { .. } | T::Orientation { .. } => {
                Error::new(Kind::Mesh, message)
            }
        }
    }
}
