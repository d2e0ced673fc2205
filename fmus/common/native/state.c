/* The FMU state of both FMI versions: a complete copy of an instance (its variables, phase,
 * time, failure and the model's state), restored (building the model anew when the state holds
 * other parameters), freed, and serialised as bytes. Over instance.c; see model.h. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"

#define MAGIC 0x47435331u          /* "GCS1" */
typedef struct Snapshot {
    struct Snapshot *next;         /* the instance's other live states */
    unsigned int magic, n_variables;
    size_t size;                   /* doubles in the model state */
    int phase, built, initialized, has_model;
    double time, start_time;
    double values[N_VARIABLES], built_from[N_VARIABLES];
    char failed[512];
    double model[];                /* the model state */
} Snapshot;

/* whether ``state`` is one of the live states ``inst`` made (never reads a freed one) */
static Snapshot **find(Instance *inst, const void *state)
{
    for (Snapshot **link = (Snapshot **)&inst->states; *link; link = &(*link)->next)
        if (*link == state)
            return link;
    return NULL;
}

static void keep(Instance *inst, Snapshot *s)
{
    s->next = inst->states;
    inst->states = s;
}

Status instance_get_state(Instance *inst, void **state)
{
    if (!state)
        return misuse(inst, "getFMUstate: NULL state pointer");
    if (*state && instance_free_state(inst, state) != STATUS_OK)   /* a state to reuse: replaced */
        return STATUS_ERROR;
    size_t size = inst->model ? model_state_size(inst->model) : 0;
    Snapshot *s = calloc(1, sizeof *s + size * sizeof(double));
    if (!s)
        return misuse(inst, "getFMUstate: out of memory");
    s->magic = MAGIC;
    s->n_variables = N_VARIABLES;
    s->size = size;
    s->phase = (int)inst->phase;
    s->built = inst->built;
    s->initialized = inst->initialized;
    s->has_model = inst->model != NULL;
    s->time = inst->time;
    s->start_time = inst->start_time;
    memcpy(s->values, inst->values, sizeof s->values);
    memcpy(s->built_from, inst->built_from, sizeof s->built_from);
    if (inst->failed)
        snprintf(s->failed, sizeof s->failed, "%s", inst->failed);
    if (inst->model)
        model_get_state(inst->model, s->model);
    keep(inst, s);
    *state = s;
    return STATUS_OK;
}

Status instance_set_state(Instance *inst, const void *state)
{
    const Snapshot *s = state;
    if (!s || !find(inst, s))
        return misuse(inst, "setFMUstate: the state was not made by this instance, or it was freed");
    if (s->magic != MAGIC || s->n_variables != N_VARIABLES)
        return misuse(inst, "setFMUstate: the state was not made by this FMU");
    if (s->has_model) {
        int same = inst->model != NULL;
        for (int i = 0; same && i < N_VARIABLES; i++)
            if (VARIABLES[i].role == ROLE_PARAMETER && memcmp(&s->built_from[i], &inst->built_from[i], sizeof(double)))
                same = 0;
        if (!same) {                 /* a state of other parameters: build their model */
            if (inst->model)
                model_free(inst->model);
            memcpy(inst->values, s->built_from, sizeof inst->values);
            inst->problems[0] = '\0';
            inst->model = model_new(inst);
            if (!inst->model) {
                inst->built = inst->initialized = 0;
                return instance_refuse_set_up(inst);
            }
        }
        if (model_state_size(inst->model) != s->size)
            return misuse(inst, "setFMUstate: the state holds %zu values, this model %zu", s->size,
                          model_state_size(inst->model));
        model_set_state(inst->model, s->model);
    } else if (inst->model) {
        model_free(inst->model);
        inst->model = NULL;
    }
    inst->stale = 1;
    inst->phase = (Phase)s->phase;
    inst->built = s->built;
    inst->initialized = s->initialized;
    inst->time = s->time;
    inst->start_time = s->start_time;
    memcpy(inst->values, s->values, sizeof inst->values);
    memcpy(inst->built_from, s->built_from, sizeof inst->built_from);
    free(inst->failed);
    inst->failed = NULL;
    if (s->failed[0]) {
        inst->failed = malloc(strlen(s->failed) + 1);
        if (inst->failed)
            strcpy(inst->failed, s->failed);
    }
    return STATUS_OK;
}

Status instance_free_state(Instance *inst, void **state)
{
    if (!state || !*state)
        return STATUS_OK;                      /* FMI: freeing NULL does nothing */
    Snapshot **link = find(inst, *state);
    if (!link)
        return misuse(inst, "freeFMUstate: the state was not made by this instance, or it was freed already");
    Snapshot *s = *link;
    *link = s->next;
    free(s);
    *state = NULL;
    return STATUS_OK;
}

void instance_free_states(Instance *inst)
{
    while (inst->states) {
        Snapshot *s = inst->states;
        inst->states = s->next;
        free(s);
    }
}

static size_t serialized_size(const Snapshot *s)
{
    return sizeof *s + s->size * sizeof(double);
}

Status instance_serialized_size(Instance *inst, const void *state, size_t *size)
{
    if (!state || !size)
        return misuse(inst, "serializedFMUstateSize: NULL argument");
    *size = serialized_size(state);
    return STATUS_OK;
}

Status instance_serialize(Instance *inst, const void *state, char *bytes, size_t size)
{
    if (!state || !bytes || size < serialized_size(state))
        return misuse(inst, "serializeFMUstate: %zu bytes given, %zu needed", size, state ? serialized_size(state) : 0);
    memcpy(bytes, state, serialized_size(state));
    return STATUS_OK;
}

Status instance_deserialize(Instance *inst, const char *bytes, size_t size, void **state)
{
    Snapshot header;
    if (!bytes || !state)
        return misuse(inst, "deSerializeFMUstate: NULL argument");
    if (size < sizeof header)
        return misuse(inst, "deSerializeFMUstate: %zu bytes are too few for a state of this FMU", size);
    memcpy(&header, bytes, sizeof header);
    if (header.magic != MAGIC || header.n_variables != N_VARIABLES || size != serialized_size(&header))
        return misuse(inst, "deSerializeFMUstate: the %zu bytes are not a state of this FMU", size);
    Snapshot *made = malloc(size);
    if (!made)
        return misuse(inst, "deSerializeFMUstate: out of memory");
    memcpy(made, bytes, size);
    if (*state && instance_free_state(inst, state) != STATUS_OK) {
        free(made);
        return STATUS_ERROR;
    }
    keep(inst, made);
    *state = made;
    return STATUS_OK;
}
