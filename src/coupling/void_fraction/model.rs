//! The void-fraction models by name ([`VoidFractionModel`], the scene's table) and with
//! their parameters ([`Spreading`]).

use crate::scene::names::{named_enum, unknown_name_message};
use serde::{Deserialize, Serialize};

named_enum!(
    /// How a particle's volume is spread over cells.
    VoidFractionModel, "void fraction model", default = Divided, {
        /// All of V_p in the cell of the centre (particle centroid method); discontinuous in
        /// time as the centre crosses a face.
        Centre => "centre",
        /// 29 satellite points of equal volume, each in its own cell (CFDEMcoupling's
        /// dividedVoidFraction).
        Divided => "divided",
        /// V_p shared equally by the cells whose centres lie inside the sphere (for particles
        /// larger than cells: about 8 cells per diameter or more); the centre's cell when none.
        BigParticle => "big_particle",
        /// Trilinear weights to the 8 cell centres around the particle centre (cloud-in-cell).
        Trilinear => "trilinear",
        /// Gaussian kernel exp(-r^2 / (2 sigma^2)) over the cell centres within 3 sigma.
        Gaussian => "gaussian",
    }
);

named_enum!(
    /// The void fraction the drag laws see at a particle.
    DragVoidFraction, "drag void fraction", default = Cell, {
        /// The fluid cells' void fraction at the particle (the weighted mean over its own
        /// cells, or trilinear, as `coupling.interpolation` says).
        Cell => "cell",
        /// A tent kernel centred on the particle over its neighbours' volumes
        /// ([`crate::coupling::void_fraction::neighbourhood`]), the fluid's velocity taken to
        /// the local packing.
        Neighbourhood => "neighbourhood",
        /// The cell's solid resolved along gravity: a uniform slab as high as its spread
        /// ([`crate::coupling::void_fraction::profile`]), the fluid's velocity taken to that
        /// packing.
        Profile => "profile",
    }
);

/// A [`VoidFractionModel`] with its parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Spreading {
    Centre,
    Divided,
    BigParticle,
    Trilinear,
    /// `sigma`, m, > 0.
    Gaussian {
        sigma: f64,
    },
}

impl Spreading {
    /// The kernel for `model`; `gaussian_sigma` (m) is used by `gaussian` only.
    pub fn new(model: VoidFractionModel, gaussian_sigma: f64) -> Spreading {
        match model {
            VoidFractionModel::Centre => Spreading::Centre,
            VoidFractionModel::Divided => Spreading::Divided,
            VoidFractionModel::BigParticle => Spreading::BigParticle,
            VoidFractionModel::Trilinear => Spreading::Trilinear,
            VoidFractionModel::Gaussian => Spreading::Gaussian {
                sigma: gaussian_sigma,
            },
        }
    }

    /// The model this kernel implements.
    pub fn model(self) -> VoidFractionModel {
        match self {
            Spreading::Centre => VoidFractionModel::Centre,
            Spreading::Divided => VoidFractionModel::Divided,
            Spreading::BigParticle => VoidFractionModel::BigParticle,
            Spreading::Trilinear => VoidFractionModel::Trilinear,
            Spreading::Gaussian { .. } => VoidFractionModel::Gaussian,
        }
    }
}
