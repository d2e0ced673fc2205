/* What fmi3.c and fmi3refused.c share: the FMI 3.0 status of each Status, and the instance of
 * an fmi3Instance (fmi3Error for NULL). */
#ifndef FMI3_GLUE_H
#define FMI3_GLUE_H

#include "fmi3Functions.h"
#include "model.h"

static const fmi3Status STATUS3[] = {fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal};

#define INSTANCE(c) Instance *inst = (Instance *)(c); if (!inst) return fmi3Error

#endif
