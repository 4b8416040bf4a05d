/*---------------------------------------------------------------------------*\
  shmEcho -- the solver's side of the exchange of fluidizeShm.H without
  OpenFOAM, to test the exchange from C++ (tests/openfoam_shm.rs). It acts as
  fluidizeFoam does, and answers each step with values derived from what
  fluidize sent, so that a round trip checks every array:
    cell centres (i, 2 i, 3 i), volumes i + 0.5
    U = U_s + source,  p = eps + 10 eps_old + 100 K_sl,  grad p = 2 source
    point cell = floor(x) of each point (-1 for x < 0)
    patch flow f = x component of inlet velocity f
    stats = (step, time, dt, n_points_used, 0...)
  Usage: shmEcho [--crash-after N] -shm PATH  (the solver's own -shm option;
         --crash-after N: abort() at step N, a crashed solver)
  Copyright (C) the fluidize authors. GPL-3.0-or-later.
\*---------------------------------------------------------------------------*/

#include "fluidizeShmPosix.H"
#include <cmath>
#include <cstdlib>
#include <iostream>

using namespace fluidizeShm;

int main(int argc, char* argv[])
{
    long crashAfter = -1;
    std::string path;
    for (int i = 1; i + 1 < argc; i += 2)
    {
        const std::string opt(argv[i]);
        if (opt == "--crash-after") crashAfter = std::atol(argv[i + 1]);
        else if (opt == "-shm") path = argv[i + 1];
        else
        {
            std::cerr << "shmEcho: unknown option " << opt << "\n";
            return 2;
        }
    }
    if (path.empty())
    {
        std::cerr << "usage: shmEcho [--crash-after N] -shm PATH\n";
        return 2;
    }
    try
    {
        Segment s = mapSegment(path);
        checkLayout(s);
        const std::uint64_t nc = s.at<std::uint64_t>(OFF_N_CELLS);
        s.at<std::uint64_t>(OFF_SOLVER_PID) = std::uint64_t(::getpid());
        double* cc = s.array<double>(ARRAY_CELL_CENTRES);
        double* cv = s.array<double>(ARRAY_CELL_VOLUMES);
        for (std::uint64_t i = 0; i < nc; ++i)
        {
            cc[3*i] = double(i); cc[3*i + 1] = 2.0*i; cc[3*i + 2] = 3.0*i;
            cv[i] = i + 0.5;
        }
        s.store32(OFF_SOLVER_STATUS, SOLVER_READY);
        std::uint64_t seq = 1;
        s.store(OFF_SOLVER_SEQ, seq);
        for (long step = 1; ; ++step)
        {
            if (!waitHost(s, seq, 60))
            {
                std::cerr << "shmEcho: fluidize gone or silent\n";
                return 1;
            }
            if (s.load32(OFF_STATUS) == STATUS_SHUTDOWN)
            {
                s.store32(OFF_SOLVER_STATUS, SOLVER_STOPPED);
                s.store(OFF_SOLVER_SEQ, seq + 1);
                std::cout << "shmEcho: shutdown after " << step - 1 << " steps\n";
                return 0;
            }
            if (s.load32(OFF_STATUS) == STATUS_WRITE)
            {
                // Nothing to write: answer, no step.
                s.store(OFF_SOLVER_SEQ, ++seq);
                --step;
                continue;
            }
            checkArrays(s);
            if (step == crashAfter)
            {
                std::cerr << "shmEcho: crashing at step " << step << " as asked\n";
                std::abort();
            }
            const double* e = s.array<double>(ARRAY_VOID_FRACTION);
            const double* e0 = s.array<double>(ARRAY_VOID_FRACTION_OLD);
            const double* k = s.array<double>(ARRAY_KSL);
            const double* us = s.array<double>(ARRAY_PARTICLE_VELOCITY);
            const double* src = s.array<double>(ARRAY_EXPLICIT_SOURCE);
            double* u = s.array<double>(ARRAY_VELOCITY);
            double* p = s.array<double>(ARRAY_PRESSURE);
            double* gp = s.array<double>(ARRAY_PRESSURE_GRADIENT);
            for (std::uint64_t i = 0; i < nc; ++i)
            {
                for (int a = 0; a < 3; ++a)
                {
                    u[3*i + a] = us[3*i + a] + src[3*i + a];
                    gp[3*i + a] = 2*src[3*i + a];
                }
                p[i] = e[i] + 10*e0[i] + 100*k[i];
            }
            const std::uint64_t np = s.at<std::uint64_t>(OFF_N_POINTS_USED);
            const double* pts = s.array<double>(ARRAY_POINTS);
            std::int32_t* pc = s.array<std::int32_t>(ARRAY_POINT_CELLS);
            for (std::uint64_t i = 0; i < np; ++i)
            {
                pc[i] = pts[3*i] < 0 ? -1 : std::int32_t(std::floor(pts[3*i]));
            }
            const double* in = s.array<double>(ARRAY_INLET_VELOCITY);
            double* flow = s.array<double>(ARRAY_PATCH_FLOW);
            for (std::uint64_t f = 0; f < N_FACES; ++f) flow[f] = in[3*f];
            double* st = s.array<double>(ARRAY_SOLVER_STATS);
            for (std::uint64_t j = 0; j < N_STATS; ++j) st[j] = 0;
            st[0] = step;
            st[1] = s.at<double>(OFF_TIME);
            st[2] = s.at<double>(OFF_DT);
            st[3] = double(np);
            seq += 1;
            s.store(OFF_SOLVER_SEQ, seq);
        }
    }
    catch (const std::string& e)
    {
        std::cerr << "shmEcho: " << e << "\n";
        return 1;
    }
}
