/* SPDX-License-Identifier: MIT */
/* omnisim: physical simulation of omnidirectional robots. The one header to include. */
#ifndef OMNISIM_H
#define OMNISIM_H

#define OMNISIM_VERSION "0.1.0"

#include "scalar.h"
#include "model.h"
#include "params.h"
#if !defined(OMNI_RT32) /* (the real-time profile is the plant's step alone: docs/mcu.md) */
#include "can.h"
#include "metrics.h"
#include "batch.h"
#include "team.h"
#endif

#endif
