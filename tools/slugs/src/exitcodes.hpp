// Exit codes.  By default upstream's: 0 for either verdict, 1 on any error.  With
// --distinctExitCodes the verdict and the reason for stopping are told apart.
#pragma once
constexpr int EXIT_OK = 0;
constexpr int EXIT_ERROR = 1;
constexpr int EXIT_REALIZABLE = 10;
constexpr int EXIT_UNREALIZABLE = 20;
constexpr int EXIT_TIME_LIMIT = 3;
constexpr int EXIT_MEMORY_LIMIT = 4;
