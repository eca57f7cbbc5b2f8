// Resource limits: a wall-clock limit (SIGALRM) and a memory limit (BuDDy node-table cap
// plus a resident-set check at every garbage collection).  Exceeding one prints a clear
// `Error: ... limit exceeded` message and exits instead of thrashing.
#pragma once

enum class LimitKind { Time, Memory };

struct Limits {
    double timeSeconds = 0;   // 0: none
    long memoryMB = 0;        // 0: none
    bool distinctExitCodes = false;
};

void installLimits(const Limits &l);
[[noreturn]] void limitExceeded(LimitKind k);
void checkMemoryLimit();
long peakRssKB();
double cpuSeconds();
// Node-table cap derived from the memory limit (0 when unlimited).
long maxNodesForMemory(long memoryMB);
