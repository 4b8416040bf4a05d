/*---------------------------------------------------------------------------*\
  fluidizeShm.H -- the shared-memory exchange between fluidize and its OpenFOAM
  solver: the ONE document of the layout. fluidize (src/backends/openfoam/shm/mod.rs)
  and the C++ side (fluidizeFoam, shmEcho) both follow it; a Rust test parses
  the `constexpr` lines below and checks the Rust constants against them.

  Copyright (C) the fluidize authors. GPL-3.0-or-later.

  The segment is one file (fluidize creates it, mode 0600, in /dev/shm or the
  run directory), mapped by both processes. Little-endian, native alignment.

  Header (HEADER_BYTES bytes; every field at the byte offset named OFF_*):
    magic            u64  MAGIC ("FLDZSHM" + 0)
    layout_version   u32  written by fluidize: LAYOUT_VERSION
    header_bytes     u32  HEADER_BYTES
    n_cells          u64  cells of the mesh (fluidize's grid: x fastest)
    n_points         u64  capacity of the points array
    host_pid         u64  fluidize's process id
    solver_pid       u64  the solver's process id (solver writes at start)
    time             f64  simulated time at the end of the step asked for, s
    dt               f64  the step asked for, s
    host_seq         u64  fluidize's sequence counter (own 64-byte line)
    solver_seq       u64  the solver's sequence counter (own 64-byte line)
    status           u32  fluidize: STATUS_RUNNING or STATUS_SHUTDOWN
    solver_status    u32  solver: SOLVER_STARTING, _READY, _ERROR, _STOPPED
    solver_version   u32  the layout version the solver was built with
    n_points_used    u64  points to locate this step (<= n_points)
    offsets[N_ARRAYS] u64 byte offset of each array (ARRAY_* index), each a
                          multiple of ALIGN; written by fluidize
    message          MESSAGE_BYTES of NUL-terminated text: the solver's error

  Arrays (f64 unless said; vectors as x,y,z per entry), who writes them:
    CELL_CENTRES  3 n_cells  solver, once before READY   (m)
    CELL_VOLUMES    n_cells  solver, once                (m^3)
    VELOCITY      3 n_cells  solver, each step: interstitial U (m/s)
    PRESSURE        n_cells  solver, each step: p (Pa, hydrostatic included)
    PRESSURE_GRADIENT 3 n_cells solver, each step (Pa/m)
    POINT_CELLS     n_points solver, each step: i32 cell of each point, -1 outside
    PATCH_FLOW      6        solver, each step: outward fluid volume flow through
                             x_min, x_max, y_min, y_max, z_min, z_max (m^3/s)
    SOLVER_STATS    8        solver, each step: pressure iterations, final
                             pressure residual, continuity error (volume fraction
                             per step), max Courant number, momentum iterations
    POINTS        3 n_points fluidize: points to locate (m)
    VOID_FRACTION   n_cells  fluidize: eps at the end of the step
    VOID_FRACTION_OLD n_cells fluidize: eps at the start of the step
    KSL             n_cells  fluidize: implicit drag coefficient, kg/(m^3 s)
    PARTICLE_VELOCITY 3 n_cells fluidize: U_s, m/s
    EXPLICIT_SOURCE 3 n_cells fluidize: other particle forces on the fluid, N/m^3
    INLET_VELOCITY 3 x 6     fluidize: superficial velocity of each box face
                             (same order as PATCH_FLOW) for velocity inlets, m/s

  Protocol. A side publishes by writing its arrays, then its counter with
  release order; the peer waits for the counter with acquire order (spin
  briefly, then sleep), checking that the other process is alive.
    1. fluidize creates and fills the header (host_seq = solver_seq = 0,
       status RUNNING), starts the solver with `-shm PATH`.
    2. The solver checks MAGIC and layout_version (a mismatch: it writes
       SOLVER_ERROR and a message naming both versions, and exits 1), checks
       n_cells against its mesh, writes solver_version, solver_pid, the cell
       centres and volumes, solver_status READY, then solver_seq = 1.
    3. Step k = 1, 2, ...: fluidize writes its arrays, time, dt, n_points_used,
       then host_seq = k. The solver advances one step of dt, writes its
       arrays, then solver_seq = k + 1.
       A request with dt = 0 (layout version 2) is a locate-only exchange:
       the solver does not advance; it writes POINT_CELLS for the
       n_points_used POINTS (the other arrays are left as they were), then
       solver_seq = k + 1. fluidize uses it on an OpenFOAM case's own mesh to
       find each particle's cell before the coupling step.
    4. Shutdown: fluidize writes status SHUTDOWN, then host_seq = k + 1; the
       solver writes its fields to the case, solver_status STOPPED, then
       solver_seq = k + 2, and exits 0.
    5. Write (layout version 3), between two steps: fluidize writes status
       WRITE, then host_seq = k + 1; the solver writes its fields to the case
       at its present time (the time directory a restart starts from) and does
       not advance, then solver_seq = k + 2; fluidize writes status RUNNING
       again before its next request.
\*---------------------------------------------------------------------------*/

#ifndef fluidizeShm_H
#define fluidizeShm_H

#include <cstdint>
#include <string>

namespace fluidizeShm
{

constexpr std::uint64_t MAGIC = 0x004d48535a444c46;
constexpr std::uint32_t LAYOUT_VERSION = 3;
constexpr std::uint64_t ALIGN = 64;
constexpr std::uint64_t HEADER_BYTES = 1024;
constexpr std::uint64_t MESSAGE_BYTES = 256;

constexpr std::uint64_t OFF_MAGIC = 0;
constexpr std::uint64_t OFF_LAYOUT_VERSION = 8;
constexpr std::uint64_t OFF_HEADER_BYTES = 12;
constexpr std::uint64_t OFF_N_CELLS = 16;
constexpr std::uint64_t OFF_N_POINTS = 24;
constexpr std::uint64_t OFF_HOST_PID = 32;
constexpr std::uint64_t OFF_SOLVER_PID = 40;
constexpr std::uint64_t OFF_TIME = 48;
constexpr std::uint64_t OFF_DT = 56;
constexpr std::uint64_t OFF_HOST_SEQ = 64;
constexpr std::uint64_t OFF_SOLVER_SEQ = 128;
constexpr std::uint64_t OFF_STATUS = 192;
constexpr std::uint64_t OFF_SOLVER_STATUS = 196;
constexpr std::uint64_t OFF_SOLVER_VERSION = 200;
constexpr std::uint64_t OFF_N_POINTS_USED = 208;
constexpr std::uint64_t OFF_OFFSETS = 256;
constexpr std::uint64_t OFF_MESSAGE = 512;

constexpr std::uint32_t STATUS_RUNNING = 1;
constexpr std::uint32_t STATUS_SHUTDOWN = 2;
constexpr std::uint32_t STATUS_WRITE = 3;

constexpr std::uint32_t SOLVER_STARTING = 0;
constexpr std::uint32_t SOLVER_READY = 1;
constexpr std::uint32_t SOLVER_ERROR = 2;
constexpr std::uint32_t SOLVER_STOPPED = 3;

constexpr std::uint64_t ARRAY_CELL_CENTRES = 0;
constexpr std::uint64_t ARRAY_CELL_VOLUMES = 1;
constexpr std::uint64_t ARRAY_VELOCITY = 2;
constexpr std::uint64_t ARRAY_PRESSURE = 3;
constexpr std::uint64_t ARRAY_PRESSURE_GRADIENT = 4;
constexpr std::uint64_t ARRAY_POINT_CELLS = 5;
constexpr std::uint64_t ARRAY_PATCH_FLOW = 6;
constexpr std::uint64_t ARRAY_SOLVER_STATS = 7;
constexpr std::uint64_t ARRAY_POINTS = 8;
constexpr std::uint64_t ARRAY_VOID_FRACTION = 9;
constexpr std::uint64_t ARRAY_VOID_FRACTION_OLD = 10;
constexpr std::uint64_t ARRAY_KSL = 11;
constexpr std::uint64_t ARRAY_PARTICLE_VELOCITY = 12;
constexpr std::uint64_t ARRAY_EXPLICIT_SOURCE = 13;
constexpr std::uint64_t ARRAY_INLET_VELOCITY = 14;
constexpr std::uint64_t N_ARRAYS = 15;

constexpr std::uint64_t N_FACES = 6;
constexpr std::uint64_t N_STATS = 8;

//- A mapped segment, as the C++ side sees it.
class Segment
{
    unsigned char* base_;
    std::uint64_t bytes_;

public:
    Segment(unsigned char* base, std::uint64_t bytes) : base_(base), bytes_(bytes) {}

    template<class T> T& at(std::uint64_t off) const
    {
        return *reinterpret_cast<T*>(base_ + off);
    }
    template<class T> T* array(std::uint64_t which) const
    {
        return reinterpret_cast<T*>
        (
            base_ + at<std::uint64_t>(OFF_OFFSETS + 8*which)
        );
    }
    std::uint64_t bytes() const { return bytes_; }

    //- Entries and bytes per entry of array `which` (as layout() in fluidize).
    void shape(std::uint64_t which, std::uint64_t& n, std::uint64_t& size) const
    {
        const std::uint64_t nc = at<std::uint64_t>(OFF_N_CELLS);
        const std::uint64_t np = at<std::uint64_t>(OFF_N_POINTS);
        size = 8;
        switch (which)
        {
            case ARRAY_CELL_CENTRES: case ARRAY_VELOCITY: case ARRAY_PRESSURE_GRADIENT:
            case ARRAY_PARTICLE_VELOCITY: case ARRAY_EXPLICIT_SOURCE:
                n = 3*nc; break;
            case ARRAY_POINT_CELLS: n = np; size = 4; break;
            case ARRAY_PATCH_FLOW: n = N_FACES; break;
            case ARRAY_SOLVER_STATS: n = N_STATS; break;
            case ARRAY_POINTS: n = 3*np; break;
            case ARRAY_INLET_VELOCITY: n = 3*N_FACES; break;
            default: n = nc; break;
        }
    }

    //- Empty when every array's offset is ALIGN-aligned, past the header and its
    //  entries inside the segment, and the used count of points is within the
    //  capacity (checked before anything is written through the header); else
    //  what is wrong.
    std::string problem() const
    {
        const std::uint64_t nc = at<std::uint64_t>(OFF_N_CELLS);
        const std::uint64_t np = at<std::uint64_t>(OFF_N_POINTS);
        if (nc > bytes_ || np > bytes_)
        {
            return "the header's counts (" + std::to_string(nc) + " cells, "
                + std::to_string(np) + " points) do not fit the segment's "
                + std::to_string(bytes_) + " bytes";
        }
        for (std::uint64_t w = 0; w < N_ARRAYS; ++w)
        {
            const std::uint64_t off = at<std::uint64_t>(OFF_OFFSETS + 8*w);
            std::uint64_t n, size;
            shape(w, n, size);
            if (off % ALIGN != 0 || off < HEADER_BYTES || off > bytes_
             || n*size > bytes_ - off)
            {
                return "array " + std::to_string(w) + "'s offset "
                    + std::to_string(off) + " is outside the segment of "
                    + std::to_string(bytes_) + " bytes";
            }
        }
        const std::uint64_t used = at<std::uint64_t>(OFF_N_POINTS_USED);
        if (used > np)
        {
            return std::to_string(used) + " points to locate, the segment holds "
                + std::to_string(np);
        }
        return std::string();
    }

    std::uint64_t load(std::uint64_t off) const
    {
        return __atomic_load_n(&at<std::uint64_t>(off), __ATOMIC_ACQUIRE);
    }
    void store(std::uint64_t off, std::uint64_t v) const
    {
        __atomic_store_n(&at<std::uint64_t>(off), v, __ATOMIC_RELEASE);
    }
    std::uint32_t load32(std::uint64_t off) const
    {
        return __atomic_load_n(&at<std::uint32_t>(off), __ATOMIC_ACQUIRE);
    }
    void store32(std::uint64_t off, std::uint32_t v) const
    {
        __atomic_store_n(&at<std::uint32_t>(off), v, __ATOMIC_RELEASE);
    }
};

} // namespace fluidizeShm

#endif
