#pragma once
// Umbrella header of r2r::io: scenario and suite files (TOML), the controller registry, CSV, safe
// output files. Link r2r::io (it brings r2r::core). tests/umbrella_headers.sh checks this list.
#include "r2r/r2r.hpp"
#include "r2r/io/baseline_config.hpp"
#include "r2r/io/controllers.hpp"
#include "r2r/io/csv.hpp"
#include "r2r/io/estimator_config.hpp"
#include "r2r/io/input_file.hpp"
#include "r2r/io/limits.hpp"
#include "r2r/io/mppi_config.hpp"
#include "r2r/io/output_file.hpp"
#include "r2r/io/prediction_config.hpp"
#include "r2r/io/quality_config.hpp"
#include "r2r/io/scenario_file.hpp"
#include "r2r/io/scenario_writer.hpp"
#include "r2r/io/section_values.hpp"
#include "r2r/io/settings_fields.hpp"
#include "r2r/io/settings_keys.hpp"
#include "r2r/io/suggest.hpp"
#include "r2r/io/suite.hpp"
#include "r2r/io/tuning.hpp"
// The study engine on top of the I/O layer: its own library, r2r::study (link r2r_study).
#include "r2r/study.hpp"
