//! The effects a scene calls for ([`Effect`]): their names in summary.json, why the plan
//! includes each (for `fluidize check`), and the report order.

/// One effect a scene calls for. Effects not in the plan are never computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Effect {
    Gravity,
    NormalContact,
    TangentialFriction,
    RollingResistance,
    Rotation,
    Walls,
    Periodicity,
    OpenFaces,
    /// Particles that never move (a fixed bed): no DEM stage runs.
    FrozenParticles,
    /// The fluid side at all.
    Fluid,
    /// Drag on the particles.
    Drag,
    /// The pressure-gradient force on the particles.
    PressureGradientForce,
    /// Buoyancy on the particles.
    BuoyancyForce,
    /// The viscous force V_p div(tau) on the particles.
    ViscousForce,
    /// The virtual (added) mass force on the particles, sent back to the fluid.
    VirtualMassForce,
    /// Saffman-Mei shear lift on the particles, sent back to the fluid.
    LiftForce,
    /// The particles act back on the fluid (void fraction and momentum exchange).
    TwoWayCoupling,
    /// Rigid clumps of spheres (`[[clumps]]`).
    RigidClumps,
}

impl Effect {
    pub fn name(self) -> &'static str {
        match self {
            Effect::Gravity => "gravity",
            Effect::NormalContact => "normal_contact",
            Effect::TangentialFriction => "tangential_friction",
            Effect::RollingResistance => "rolling_resistance",
            Effect::Rotation => "rotation",
            Effect::Walls => "walls",
            Effect::Periodicity => "periodicity",
            Effect::OpenFaces => "open_faces",
            Effect::FrozenParticles => "frozen_particles",
            Effect::Fluid => "fluid",
            Effect::Drag => "drag",
            Effect::PressureGradientForce => "pressure_gradient_force",
            Effect::BuoyancyForce => "buoyancy_force",
            Effect::ViscousForce => "viscous_force",
            Effect::VirtualMassForce => "virtual_mass_force",
            Effect::LiftForce => "lift_force",
            Effect::TwoWayCoupling => "two_way_coupling",
            Effect::RigidClumps => "rigid_clumps",
        }
    }

    /// Why the plan includes this effect, for `fluidize check`.
    pub fn reason(self) -> &'static str {
        match self {
            Effect::Gravity => "scene.gravity is not zero",
            Effect::NormalContact => "the scene has particles",
            Effect::TangentialFriction => "a material or pair has friction > 0",
            Effect::RollingResistance => "contact.rolling is set and a rolling_friction > 0",
            Effect::Rotation => {
                "friction or rolling resistance can apply torques, or a particle starts spinning"
            }
            Effect::Walls => "a domain face is a wall, or [[walls]] are given",
            Effect::Periodicity => "a pair of domain faces is periodic",
            Effect::OpenFaces => "a domain face is open: particles leaving through it are removed",
            Effect::FrozenParticles => {
                "dem.frozen = true: the particles stay where they were inserted"
            }
            Effect::Fluid => "the scene has a [fluid]",
            Effect::Drag => "a fluid and particles: coupling.drag",
            Effect::PressureGradientForce => "coupling.forces lists pressure_gradient",
            Effect::BuoyancyForce => "coupling.forces lists buoyancy",
            Effect::ViscousForce => "coupling.forces lists viscous",
            Effect::VirtualMassForce => "coupling.forces lists virtual_mass",
            Effect::LiftForce => "coupling.forces lists lift",
            Effect::TwoWayCoupling => "coupling.two_way = true",
            Effect::RigidClumps => {
                "[[clumps]] are given: members contact as spheres, move as rigid bodies (their rotation is integrated whether or not `rotation` is listed)"
            }
        }
    }
}

/// Every effect, in report order.
pub const ALL_EFFECTS: [Effect; 18] = [
    Effect::Gravity,
    Effect::NormalContact,
    Effect::TangentialFriction,
    Effect::RollingResistance,
    Effect::Rotation,
    Effect::Walls,
    Effect::Periodicity,
    Effect::OpenFaces,
    Effect::FrozenParticles,
    Effect::Fluid,
    Effect::Drag,
    Effect::PressureGradientForce,
    Effect::BuoyancyForce,
    Effect::ViscousForce,
    Effect::VirtualMassForce,
    Effect::LiftForce,
    Effect::TwoWayCoupling,
    Effect::RigidClumps,
];
