// Parser for the .slugsin format (DESIGN section 4): sections, one variable per line,
// prefix formulas with `$ N` memoization buffers and `? i` references, `#` comment lines.
// Every malformed input raises ParseError with `Error: ... in line N.`
#pragma once
#include "bddwrap.hpp"
#include "variables.hpp"

#include <stdexcept>
#include <string>
#include <vector>

struct ParseError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// One node of a formula DAG; children are indices into Spec::nodes.
struct FNode {
    char op;  // '0' '1' 'v' '!' '&' '|' '^'
    int a = -1, b = -1;
    int var = -1;  // BDD variable index for 'v'
};

struct Formula {
    int first;  // first node of this formula
    int root;   // its root node (the last one)
    int line;
};

enum Section { S_NONE = -1, S_INPUT, S_OUTPUT, S_ENV_INIT, S_SYS_INIT, S_ENV_TRANS, S_SYS_TRANS,
               S_ENV_LIVENESS, S_SYS_LIVENESS, S_COUNT };

// `## Variable limits: lo<=name<=hi` comments of compiled structured specs.
struct RangeLimit {
    std::string name;  // integer variable name (without ')
    long lo, hi;
};

struct Spec {
    VarManager vars;
    std::vector<FNode> nodes;
    std::vector<Formula> formulas[S_COUNT];
    std::vector<RangeLimit> limits;
    // Build the BDD of a formula (BuDDy must be running).
    BF build(const Formula &f) const;
    BF conjunction(Section s) const;
};

Spec parseSlugsin(const std::string &path);
