/*---------------------------------------------------------------------------*\
  fluidizeShmPosix.H -- mapping the segment of fluidizeShm.H and waiting on
  fluidize's counter (POSIX: mmap, kill(pid, 0)), for fluidizeFoam and shmEcho.
  Copyright (C) the fluidize authors. GPL-3.0-or-later.
\*---------------------------------------------------------------------------*/

#ifndef fluidizeShmPosix_H
#define fluidizeShmPosix_H

#include "fluidizeShm.H"
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <string>
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

namespace fluidizeShm
{

//- Maps the file at path; throws a std::string naming what failed.
inline Segment mapSegment(const std::string& path)
{
    int fd = ::open(path.c_str(), O_RDWR);
    if (fd < 0)
    {
        throw std::string("cannot open the exchange segment ") + path + ": "
            + std::strerror(errno);
    }
    struct stat st;
    if (::fstat(fd, &st) != 0 || std::uint64_t(st.st_size) < HEADER_BYTES)
    {
        ::close(fd);
        throw std::string("the exchange segment ") + path
            + " is shorter than its header";
    }
    void* p = ::mmap
    (
        nullptr, st.st_size, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0
    );
    ::close(fd);
    if (p == MAP_FAILED)
    {
        throw std::string("cannot map ") + path + ": " + std::strerror(errno);
    }
    return Segment(static_cast<unsigned char*>(p), st.st_size);
}

//- Records an error for fluidize to read, then solver_status = ERROR.
inline void fail(const Segment& s, const std::string& text)
{
    char* msg = &s.at<char>(OFF_MESSAGE);
    std::size_t n = text.size() < MESSAGE_BYTES - 1 ? text.size() : MESSAGE_BYTES - 1;
    std::memcpy(msg, text.data(), n);
    msg[n] = '\0';
    s.store32(OFF_SOLVER_STATUS, SOLVER_ERROR);
}

//- Checks the array offsets against the segment's size and the used count of
//  points against the capacity; on a problem records it and throws.
inline void checkArrays(const Segment& s)
{
    const std::string problem = s.problem();
    if (!problem.empty())
    {
        const std::string text = "corrupt exchange segment header: " + problem;
        fail(s, text);
        throw text;
    }
}

//- Checks magic and layout version; on a mismatch records it and throws.
inline void checkLayout(const Segment& s)
{
    if (s.at<std::uint64_t>(OFF_MAGIC) != MAGIC)
    {
        throw std::string("not a fluidize exchange segment (bad magic)");
    }
    std::uint32_t v = s.at<std::uint32_t>(OFF_LAYOUT_VERSION);
    if (v != LAYOUT_VERSION)
    {
        std::string text = "layout version mismatch: fluidize wrote version "
            + std::to_string(v) + ", this solver speaks version "
            + std::to_string(LAYOUT_VERSION)
            + "; rebuild the adapter (bash adapters/openfoam/build.sh)";
        fail(s, text);
        throw text;
    }
    s.store32(OFF_SOLVER_VERSION, LAYOUT_VERSION);
    checkArrays(s);
}

//- Waits until host_seq >= want: spins a little, then sleeps 50 us per look.
//  Returns false when fluidize's process is gone or timeoutSeconds passed.
inline bool waitHost(const Segment& s, std::uint64_t want, double timeoutSeconds)
{
    const pid_t host = pid_t(s.at<std::uint64_t>(OFF_HOST_PID));
    for (int i = 0; i < 20000; ++i)
    {
        if (s.load(OFF_HOST_SEQ) >= want) return true;
    }
    timespec t0, t;
    ::clock_gettime(CLOCK_MONOTONIC, &t0);
    const timespec nap{0, 50000};
    for (long n = 0; ; ++n)
    {
        if (s.load(OFF_HOST_SEQ) >= want) return true;
        ::nanosleep(&nap, nullptr);
        if (n % 200 == 0)
        {
            if (::kill(host, 0) != 0 && errno == ESRCH) return false;
            if (::getppid() != host) return false;
            ::clock_gettime(CLOCK_MONOTONIC, &t);
            double waited = (t.tv_sec - t0.tv_sec) + 1e-9*(t.tv_nsec - t0.tv_nsec);
            if (waited > timeoutSeconds) return false;
        }
    }
}

} // namespace fluidizeShm

#endif
