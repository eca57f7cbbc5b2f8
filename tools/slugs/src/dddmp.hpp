// Writer for CUDD's DDDMP-2.0 text format (single root), as read by dd.cudd's BDD.load and
// CUDD's Dddmp_cuddBddLoad.  BuDDy has no complemented edges; DDDMP (CUDD) does and requires
// every then-edge to be regular, so nodes are rewritten into that canonical form on output.
#pragma once
#include "bddwrap.hpp"

#include <cstdio>
#include <string>
#include <vector>

struct DddmpVars {
    std::vector<std::string> names;  // file variable index -> name
    std::vector<int> bddVar;         // file variable index -> BuDDy variable
};

// varinfoNames: node lines carry the variable name (`.varinfo 3`, what dd.cudd writes);
// otherwise the variable index (`.varinfo 0`, what upstream slugs' strategies use).
// Returns false when the root depends on a variable not in `vars`, or on a write error.
bool writeDddmp(std::FILE *out, const BF &root, const DddmpVars &vars, bool varinfoNames,
                const std::vector<std::string> &commentLines = {});
