/*---------------------------------------------------------------------------*\
  fluidizeFoam -- fluidize's fluid side in OpenFOAM: the volume-averaged
  incompressible Navier-Stokes equations (Anderson & Jackson 1967), model A or
  model B (Zhou, Kuang, Chu & Yu, J. Fluid Mech. 661, 2010), PISO (Issa,
  J. Comput. Phys. 62, 1986), the particle drag implicit on the diagonal.

  Copyright (C) the fluidize authors. GPL-3.0-or-later. Compiled against
  OpenFOAM v1912 (GPL-3.0-or-later); our own code, written after reading
  pisoFoam and DPMFoam.

  Kinematic form (divided by rho; u interstitial, eps void fraction,
  k = K_sl / rho, s = S / rho, c = eps (model A) or 1 (model B),
  k_e = k (A) or k / eps (B)):

    d(eps)/dt + div(eps u) = 0
    eps_old (u - u_old)/dt + div(phi u) - u div(phi)
        = -c grad p + div(c nu grad u) + c g + k_e (U_s - u) + s

  phi is the face flux of eps u. The time derivative and convection are in the
  non-conservative form that subtracts u times the mass balance (as fluidize's
  native solver), backward Euler, convection by the scheme of fvSchemes
  (upwind in the cases fluidize writes). Pressure equation of each corrector:

    laplacian(D, p) = div(phi*) + (eps - eps_old)/dt,
    D = interpolate(eps c / a_P),  phi* = eps_f flux(H/a_P) + D (g . S_f)

  p is kinematic in the solver and sent to fluidize in Pa (times rho), with
  its hydrostatic part. A closed domain (no fixed-pressure patch) has the mean
  of the right-hand side removed (the net volume the particles push in).

  Runs two ways:
    fluidizeFoam -case DIR -shm PATH   coupled: each step's eps, K_sl, U_s,
                                       sources and dt come from fluidize
                                       through the segment of fluidizeShm.H
                                       (a request with dt = 0 only locates
                                       the points: POINTS -> POINT_CELLS)
    fluidizeFoam -case DIR             alone: eps = 1, no particles, the time
                                       loop of controlDict (fluid only)
\*---------------------------------------------------------------------------*/

#include "fvCFD.H"
#include "constrainHbyA.H"
#include "constrainPressure.H"
#include "fixedValueFvPatchFields.H"
#include "fluidizeShmPosix.H"

using namespace Foam;
namespace shm = fluidizeShm;

// The box faces in fluidize's order (PATCH_FLOW, INLET_VELOCITY).
static const char* faceNames[6] =
    {"x_min", "x_max", "y_min", "y_max", "z_min", "z_max"};

int main(int argc, char* argv[])
{
    argList::addNote("fluidize's volume-averaged PISO solver");
    argList::addOption("shm", "path", "fluidize's exchange segment");
    argList::addOption
    (
        "waitTimeout", "seconds", "longest wait for fluidize (default 3600)"
    );

    #include "setRootCase.H"
    #include "createTime.H"
    #include "createMesh.H"

    IOdictionary transportProperties
    (
        IOobject
        (
            "transportProperties", runTime.constant(), mesh,
            IOobject::MUST_READ_IF_MODIFIED, IOobject::NO_WRITE
        )
    );
    const dimensionedScalar nu("nu", dimViscosity, transportProperties);
    const scalar rho = readScalar(transportProperties.lookup("rho"));
    const dimensionedVector g("g", dimAcceleration, transportProperties);
    const word formulation(transportProperties.lookup("formulation"));
    if (formulation != "A" && formulation != "B")
    {
        FatalErrorInFunction
            << "formulation " << formulation << " in "
            << transportProperties.objectPath() << ": valid are A, B"
            << exit(FatalError);
    }
    const bool modelA = (formulation == "A");

    Info<< "Reading p, U, eps, ksl, Us, source" << endl;
    volScalarField p
    (
        IOobject("p", runTime.timeName(), mesh, IOobject::MUST_READ,
            IOobject::AUTO_WRITE),
        mesh
    );
    volVectorField U
    (
        IOobject("U", runTime.timeName(), mesh, IOobject::MUST_READ,
            IOobject::AUTO_WRITE),
        mesh
    );
    volScalarField eps
    (
        IOobject("eps", runTime.timeName(), mesh, IOobject::MUST_READ,
            IOobject::AUTO_WRITE),
        mesh
    );
    volScalarField epsOld("epsOld", eps);
    volScalarField ksl
    (
        IOobject("ksl", runTime.timeName(), mesh, IOobject::MUST_READ,
            IOobject::NO_WRITE),
        mesh
    );
    volVectorField Us
    (
        IOobject("Us", runTime.timeName(), mesh, IOobject::MUST_READ,
            IOobject::NO_WRITE),
        mesh
    );
    volVectorField source
    (
        IOobject("source", runTime.timeName(), mesh, IOobject::MUST_READ,
            IOobject::NO_WRITE),
        mesh
    );
    surfaceScalarField phi
    (
        IOobject("phi", runTime.timeName(), mesh, IOobject::READ_IF_PRESENT,
            IOobject::AUTO_WRITE),
        fvc::interpolate(eps)*fvc::flux(U)
    );

    label pRefCell = 0;
    scalar pRefValue = 0.0;
    const dictionary& pisoDict = mesh.solutionDict().subDict("PISO");
    setRefCell(p, pisoDict, pRefCell, pRefValue);
    const int nCorr = pisoDict.lookupOrDefault<int>("nCorrectors", 2);
    mesh.setFluxRequired(p.name());

    // The box faces' patches (by name; absent ones are -1) and the inlets'
    // velocity patches.
    labelList facePatch(6, -1);
    for (int f = 0; f < 6; ++f)
    {
        facePatch[f] = mesh.boundaryMesh().findPatchID(faceNames[f]);
    }

    // The exchange.
    autoPtr<shm::Segment> seg;
    std::uint64_t seq = 0;
    const scalar waitTimeout = args.lookupOrDefault<scalar>("waitTimeout", 3600);
    if (args.found("shm"))
    {
        const fileName path = args["shm"];
        try
        {
            seg.reset(new shm::Segment(shm::mapSegment(path)));
            shm::checkLayout(seg());
        }
        catch (const std::string& e)
        {
            FatalErrorInFunction << e.c_str() << exit(FatalError);
        }
        const shm::Segment& s = seg();
        if (s.at<std::uint64_t>(shm::OFF_N_CELLS) != std::uint64_t(mesh.nCells()))
        {
            std::string text = "the segment has "
                + std::to_string(s.at<std::uint64_t>(shm::OFF_N_CELLS))
                + " cells, the mesh of " + runTime.path() + " has "
                + std::to_string(mesh.nCells());
            shm::fail(s, text);
            FatalErrorInFunction << text.c_str() << exit(FatalError);
        }
        s.at<std::uint64_t>(shm::OFF_SOLVER_PID) = std::uint64_t(::getpid());
        double* cc = s.array<double>(shm::ARRAY_CELL_CENTRES);
        double* cv = s.array<double>(shm::ARRAY_CELL_VOLUMES);
        forAll(mesh.C(), i)
        {
            for (int a = 0; a < 3; ++a) cc[3*i + a] = mesh.C()[i][a];
            cv[i] = mesh.V()[i];
        }
        s.store32(shm::OFF_SOLVER_STATUS, shm::SOLVER_READY);
        seq = 1;
        s.store(shm::OFF_SOLVER_SEQ, seq);
        Info<< "Exchange segment " << path << " ready" << endl;
    }

    label pressureIterations = 0;
    scalar pressureResidual = 0;
    label momentumIterations = 0;

    // One PISO step of deltaT with the current eps, epsOld, ksl, Us, source.
    auto pisoStep = [&]()
    {
        const dimensionedScalar dt = runTime.deltaT();
        volScalarField c("c", eps);
        volScalarField ke("ke", ksl);
        if (!modelA)
        {
            c = dimensionedScalar("one", dimless, 1.0);
            ke = ksl/eps;
        }
        const volScalarField dEpsdt((eps - epsOld)/dt);

        fvVectorMatrix UEqn
        (
            fvm::Sp(epsOld/dt, U) - epsOld/dt*U.oldTime()
          + fvm::div(phi, U) - fvm::Sp(fvc::div(phi), U)
          - fvm::laplacian(fvc::interpolate(c)*nu, U)
          + fvm::Sp(ke, U)
         ==
            ke*Us + source
        );
        // The momentum predictor with the old pressure.
        const SolverPerformance<vector> sp =
            solve(UEqn == c*(g - fvc::grad(p)));
        momentumIterations = cmptSum(sp.nIterations());

        pressureIterations = 0;
        for (int corr = 0; corr < nCorr; ++corr)
        {
            const volScalarField rAU(1.0/UEqn.A());
            volVectorField HbyA(constrainHbyA(rAU*UEqn.H(), U, p));
            const surfaceScalarField D
            (
                "D", fvc::interpolate(eps*c*rAU, "interpolate(D)")
            );
            surfaceScalarField phiHbyA
            (
                "phiHbyA",
                fvc::interpolate(eps)*fvc::flux(HbyA) + D*(g & mesh.Sf())
            );
            constrainPressure(p, eps, U, phiHbyA, D);

            volScalarField rhs("rhs", fvc::div(phiHbyA) + dEpsdt);
            if (p.needReference())
            {
                // Closed domain: remove the mean (the net volume pushed in).
                rhs -= dimensionedScalar
                (
                    "mean", rhs.dimensions(),
                    gSum((rhs.primitiveField()*mesh.V().field())())
                   /gSum(mesh.V().field())
                );
            }
            fvScalarMatrix pEqn(fvm::laplacian(D, p) == rhs);
            pEqn.setReference(pRefCell, pRefValue);
            const bool last = (corr == nCorr - 1);
            solverPerformance ps =
                pEqn.solve(mesh.solver(p.select(last)));
            pressureIterations += ps.nIterations();
            pressureResidual = ps.finalResidual();
            phi = phiHbyA - pEqn.flux();
            U = HbyA + rAU*c*(g - fvc::grad(p));
            U.correctBoundaryConditions();
        }
    };

    // Sets the velocity of fixedValue patches on the box faces from fluidize's
    // superficial inlet velocities: interstitial = superficial / eps of the face.
    auto setInlets = [&](const double* inlet)
    {
        for (int f = 0; f < 6; ++f)
        {
            const label pi = facePatch[f];
            if (pi < 0) continue;
            fvPatchVectorField& Ub = U.boundaryFieldRef()[pi];
            if (!isA<fixedValueFvPatchVectorField>(Ub) || Ub.type() == "noSlip")
            {
                continue;
            }
            const vector v(inlet[3*f], inlet[3*f + 1], inlet[3*f + 2]);
            const scalarField epsb(eps.boundaryField()[pi].patchInternalField());
            vectorField val(Ub.size());
            forAll(val, i) val[i] = v/epsb[i];
            Ub == val;
        }
    };

    // The cell of each point fluidize asked for (-1 outside every cell).
    auto locatePoints = [&](const shm::Segment& s)
    {
        const std::uint64_t np = s.at<std::uint64_t>(shm::OFF_N_POINTS_USED);
        const double* pts = s.array<double>(shm::ARRAY_POINTS);
        std::int32_t* pc = s.array<std::int32_t>(shm::ARRAY_POINT_CELLS);
        for (std::uint64_t i = 0; i < np; ++i)
        {
            pc[i] = std::int32_t
            (
                mesh.findCell(point(pts[3*i], pts[3*i + 1], pts[3*i + 2]))
            );
        }
    };

    // What the step left: fields, point cells, flows, statistics.
    auto publish = [&](const shm::Segment& s)
    {
        double* u = s.array<double>(shm::ARRAY_VELOCITY);
        double* pp = s.array<double>(shm::ARRAY_PRESSURE);
        double* gp = s.array<double>(shm::ARRAY_PRESSURE_GRADIENT);
        const volVectorField gradp(fvc::grad(p));
        forAll(U, i)
        {
            for (int a = 0; a < 3; ++a)
            {
                u[3*i + a] = U[i][a];
                gp[3*i + a] = rho*gradp[i][a];
            }
            pp[i] = rho*p[i];
        }
        locatePoints(s);
        double* flow = s.array<double>(shm::ARRAY_PATCH_FLOW);
        for (int f = 0; f < 6; ++f)
        {
            // 0 on periodic (cyclic) and empty faces, as fluidize's native side.
            const label pi = facePatch[f];
            flow[f] =
                (pi < 0 || polyPatch::constraintType(mesh.boundaryMesh()[pi].type()))
              ? 0.0 : gSum(phi.boundaryField()[pi]);
        }
        const volScalarField cont
        (
            mag((eps - epsOld)/runTime.deltaT() + fvc::div(phi))
           *runTime.deltaT()
        );
        const scalarField courant
        (
            0.5*fvc::surfaceSum(mag(phi))().primitiveField()
           /eps.primitiveField()/mesh.V().field()*runTime.deltaTValue()
        );
        double* st = s.array<double>(shm::ARRAY_SOLVER_STATS);
        st[0] = pressureIterations;
        st[1] = pressureResidual;
        st[2] = gMax(cont.primitiveField());
        st[3] = gMax(courant);
        st[4] = momentumIterations;
        for (std::uint64_t k = 5; k < shm::N_STATS; ++k) st[k] = 0;
    };

    if (!seg.valid())
    {
        Info<< "Running alone (no -shm): eps = 1, no particles" << endl;
        while (runTime.loop())
        {
            Info<< "Time = " << runTime.timeName() << endl;
            epsOld = eps;
            pisoStep();
            runTime.write();
        }
        Info<< "End" << endl;
        return 0;
    }

    const shm::Segment& s = seg();
    const label nc = mesh.nCells();
    while (true)
    {
        if (!shm::waitHost(s, seq, waitTimeout))
        {
            FatalErrorInFunction
                << "fluidize (pid " << label(s.at<std::uint64_t>(shm::OFF_HOST_PID))
                << ") stopped answering or is gone; exiting"
                << exit(FatalError);
        }
        if (s.load32(shm::OFF_STATUS) == shm::STATUS_SHUTDOWN)
        {
            runTime.writeNow();
            s.store32(shm::OFF_SOLVER_STATUS, shm::SOLVER_STOPPED);
            s.store(shm::OFF_SOLVER_SEQ, seq + 1);
            Info<< "Shutdown asked by fluidize at t = " << runTime.timeName()
                << endl;
            break;
        }
        if (s.load32(shm::OFF_STATUS) == shm::STATUS_WRITE)
        {
            // A checkpoint: the fields at the present time, no step.
            runTime.writeNow();
            Info<< "Fields written for fluidize's checkpoint at t = "
                << runTime.timeName() << endl;
            seq += 1;
            s.store(shm::OFF_SOLVER_SEQ, seq);
            continue;
        }
        // Nothing read or written through a corrupt header.
        try
        {
            shm::checkArrays(s);
        }
        catch (const std::string& e)
        {
            FatalErrorInFunction << e.c_str() << exit(FatalError);
        }
        if (s.at<double>(shm::OFF_DT) == 0)
        {
            // Locate-only exchange: the cells of the points, no step.
            locatePoints(s);
            seq += 1;
            s.store(shm::OFF_SOLVER_SEQ, seq);
            continue;
        }
        const double* e = s.array<double>(shm::ARRAY_VOID_FRACTION);
        const double* e0 = s.array<double>(shm::ARRAY_VOID_FRACTION_OLD);
        const double* k = s.array<double>(shm::ARRAY_KSL);
        const double* us = s.array<double>(shm::ARRAY_PARTICLE_VELOCITY);
        const double* src = s.array<double>(shm::ARRAY_EXPLICIT_SOURCE);
        for (label i = 0; i < nc; ++i)
        {
            eps[i] = e[i];
            epsOld[i] = e0[i];
            ksl[i] = k[i]/rho;
            for (int a = 0; a < 3; ++a)
            {
                Us[i][a] = us[3*i + a];
                source[i][a] = src[3*i + a]/rho;
            }
        }
        eps.correctBoundaryConditions();
        epsOld.correctBoundaryConditions();
        runTime.setDeltaT(s.at<double>(shm::OFF_DT));
        ++runTime;
        setInlets(s.array<double>(shm::ARRAY_INLET_VELOCITY));
        pisoStep();
        publish(s);
        seq += 1;
        s.store(shm::OFF_SOLVER_SEQ, seq);
    }
    return 0;
}
