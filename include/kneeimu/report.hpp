// Old name of the angles.csv header (the writer moved to the angle stage): use kneeimu/angles_csv.hpp.
#pragma once
#include "kneeimu/angles_csv.hpp"
