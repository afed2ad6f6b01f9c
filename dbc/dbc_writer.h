// DBC writer: a Database back to DBC text, and a structural comparison.
//
// write() emits everything the parser models (dbc/dbc.h): VERSION, NS_, BS_,
// BU_, VAL_TABLE_, BO_/SG_ (multiplexing M, mN, mNM; receivers), BO_TX_BU_,
// CM_ on the network, nodes, messages and signals, BA_DEF_, BA_DEF_DEF_, BA_
// in every scope but EV_, VAL_, SIG_VALTYPE_ and SG_MUL_VAL_. Extended ids
// are written with bit 31 set. Numbers are written in their shortest exact
// decimal form, so parse(write(db)) == db (see first_difference()).
//
// What the parser drops is not written: environment variables (EV_ and their
// comments, attributes and value descriptions), SIG_GROUP_, BS_ timing,
// SGTYPE_, and the *_REL_ attributes. One string cannot be written: a
// comment or unit ending in a backslash (the DBC format has no escape for it);
// write() throws std::runtime_error naming the object.
#pragma once

#include <string>

#include "dbc/dbc.h"

namespace vcanoid::dbc {

std::string write(const Database& db);

// "" when a and b describe the same database (ignoring the file name, source
// line numbers and parse warnings), else a description of the first
// difference, e.g. "message 0x100 JOINT_CMD signal MODE: length 4 vs 5".
std::string first_difference(const Database& a, const Database& b);

}  // namespace vcanoid::dbc
