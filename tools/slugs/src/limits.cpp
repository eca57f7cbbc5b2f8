#include "limits.hpp"

#include "exitcodes.hpp"

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sys/resource.h>
#include <sys/time.h>
#include <unistd.h>

static Limits g_limits;

long peakRssKB() {
    // VmHWM is this program's own high-water mark; getrusage's ru_maxrss may carry the
    // parent's resident set over fork/exec.
    if (FILE *f = std::fopen("/proc/self/status", "r")) {
        char line[256];
        long kb = -1;
        while (std::fgets(line, sizeof line, f))
            if (std::strncmp(line, "VmHWM:", 6) == 0) kb = std::atol(line + 6);
        std::fclose(f);
        if (kb >= 0) return kb;
    }
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return ru.ru_maxrss;
}

double cpuSeconds() {
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return ru.ru_utime.tv_sec + ru.ru_stime.tv_sec + 1e-6 * (ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}

static long currentRssKB() {
    FILE *f = std::fopen("/proc/self/statm", "r");
    if (!f) return peakRssKB();
    long pages = 0, rss = 0;
    if (std::fscanf(f, "%ld %ld", &pages, &rss) != 2) rss = 0;
    std::fclose(f);
    return rss * (sysconf(_SC_PAGESIZE) / 1024);
}

static void onAlarm(int) {
    static const char msg[] = "Error: time limit exceeded; stopping.\n";
    ssize_t w = write(2, msg, sizeof(msg) - 1);
    (void)w;
    _exit(g_limits.distinctExitCodes ? EXIT_TIME_LIMIT : EXIT_ERROR);
}

void installLimits(const Limits &l) {
    g_limits = l;
    if (l.timeSeconds > 0) {
        std::signal(SIGALRM, onAlarm);
        struct itimerval it;
        std::memset(&it, 0, sizeof(it));
        long us = static_cast<long>(l.timeSeconds * 1e6);
        it.it_value.tv_sec = us / 1000000;
        it.it_value.tv_usec = us % 1000000;
        setitimer(ITIMER_REAL, &it, nullptr);
    }
}

void limitExceeded(LimitKind k) {
    if (k == LimitKind::Time) {
        std::fprintf(stderr, "Error: time limit of %g s exceeded; stopping.\n", g_limits.timeSeconds);
    } else {
        std::fprintf(stderr, "Error: memory limit of %ld MB exceeded (BDD node table full); stopping.\n",
                     g_limits.memoryMB);
    }
    std::fflush(stderr);
    std::_Exit(g_limits.distinctExitCodes ? (k == LimitKind::Time ? EXIT_TIME_LIMIT : EXIT_MEMORY_LIMIT)
                                          : EXIT_ERROR);
}

void checkMemoryLimit() {
    if (g_limits.memoryMB > 0 && currentRssKB() > g_limits.memoryMB * 1024) limitExceeded(LimitKind::Memory);
}

long maxNodesForMemory(long memoryMB) {
    if (memoryMB <= 0) return 0;
    // BuDDy: 20 bytes per node plus the operator caches (about 1/4 of the table, 16 bytes each),
    // and the table doubles on resize, so keep some headroom.
    long bytes = memoryMB * 1024L * 1024L;
    long n = bytes / 32;
    if (n > 2000000000L) n = 2000000000L;
    if (n < 10000) n = 10000;
    return n;
}
