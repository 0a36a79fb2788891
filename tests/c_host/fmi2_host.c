/*
 * A plain C FMI 2.0 co-simulation host, as FMI importers load FMUs (dlopen RTLD_NOW|RTLD_LOCAL):
 * the test fixture of tests/test_c_host.py. No Python anywhere in this program.
 *
 *   fmi2_host BINARY.so RESOURCE_URI GUID < script
 *
 * The script is one command per line; each prints "<command> <status>" (and values) to stdout:
 *   instantiate NAME | setup T0 | enter | exit | terminate | reset | free | free_again
 *   setr VR X | seti VR N | setb VR 0/1 | sets VR TEXT       set one variable
 *   getr VR... | geti VR... | getb VR... | gets VR...        print values (%.17g)
 *   dostep T H
 *   run N H NIN VR... NOUT VR...   then N lines of NIN inputs: set, step, print NOUT outputs per step
 *   savestate | restorestate | serialize | deserialize       FMU state (one slot, one byte buffer)
 *   null_vr_get | null_value_set | garbage_component | garbage_state | huge_nvr   hostile calls
 *   unsupported                                              directional derivative etc.
 *   second         with BINARY2 URI2 GUID2 as extra arguments: a second FMU's library in the same
 *                  process — instantiate, initialise, 200 steps of 5 ms, terminate, free
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef void (*Logger)(void *, const char *, fmi2Status, const char *, const char *, ...);
typedef struct {
    Logger logger;
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, fmi2Status);
    void *componentEnvironment;
} Callbacks;

static void logger(void *env, const char *name, fmi2Status status, const char *category, const char *message, ...) {
    char text[4096];
    va_list args;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    fprintf(stderr, "[%s %d %s] %s\n", name, (int)status, category, text);
}

static void *lib;
static void *sym(const char *name) {
    void *f = dlsym(lib, name);
    if (!f) { fprintf(stderr, "missing %s\n", name); exit(3); }
    return f;
}

int main(int argc, char **argv) {
    if (argc != 4 && argc != 7) {
        fprintf(stderr, "usage: %s BINARY RESOURCE_URI GUID [BINARY2 URI2 GUID2] < script\n", argv[0]);
        return 2;
    }
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 3; }
    fmi2Component (*instantiate)(const char *, int, const char *, const char *, const Callbacks *, int, int) =
        sym("fmi2Instantiate");
    void (*free_instance)(fmi2Component) = sym("fmi2FreeInstance");
    fmi2Status (*setup)(fmi2Component, int, double, double, int, double) = sym("fmi2SetupExperiment");
    fmi2Status (*enter)(fmi2Component) = sym("fmi2EnterInitializationMode");
    fmi2Status (*exit_init)(fmi2Component) = sym("fmi2ExitInitializationMode");
    fmi2Status (*terminate)(fmi2Component) = sym("fmi2Terminate");
    fmi2Status (*reset)(fmi2Component) = sym("fmi2Reset");
    fmi2Status (*set_real)(fmi2Component, const fmi2ValueReference *, size_t, const double *) = sym("fmi2SetReal");
    fmi2Status (*get_real)(fmi2Component, const fmi2ValueReference *, size_t, double *) = sym("fmi2GetReal");
    fmi2Status (*set_int)(fmi2Component, const fmi2ValueReference *, size_t, const int *) = sym("fmi2SetInteger");
    fmi2Status (*get_int)(fmi2Component, const fmi2ValueReference *, size_t, int *) = sym("fmi2GetInteger");
    fmi2Status (*set_bool)(fmi2Component, const fmi2ValueReference *, size_t, const int *) = sym("fmi2SetBoolean");
    fmi2Status (*get_bool)(fmi2Component, const fmi2ValueReference *, size_t, int *) = sym("fmi2GetBoolean");
    fmi2Status (*set_str)(fmi2Component, const fmi2ValueReference *, size_t, const char *const *) = sym("fmi2SetString");
    fmi2Status (*get_str)(fmi2Component, const fmi2ValueReference *, size_t, const char **) = sym("fmi2GetString");
    fmi2Status (*do_step)(fmi2Component, double, double, int) = sym("fmi2DoStep");
    fmi2Status (*get_state)(fmi2Component, fmi2FMUstate *) = sym("fmi2GetFMUstate");
    fmi2Status (*set_state)(fmi2Component, fmi2FMUstate) = sym("fmi2SetFMUstate");
    fmi2Status (*free_state)(fmi2Component, fmi2FMUstate *) = sym("fmi2FreeFMUstate");
    fmi2Status (*state_size)(fmi2Component, fmi2FMUstate, size_t *) = sym("fmi2SerializedFMUstateSize");
    fmi2Status (*serialize)(fmi2Component, fmi2FMUstate, char *, size_t) = sym("fmi2SerializeFMUstate");
    fmi2Status (*deserialize)(fmi2Component, const char *, size_t, fmi2FMUstate *) = sym("fmi2DeSerializeFMUstate");
    fmi2Status (*directional)(fmi2Component, const fmi2ValueReference *, size_t, const fmi2ValueReference *, size_t,
                              const double *, double *) = sym("fmi2GetDirectionalDerivative");
    const char *(*version)(void) = sym("fmi2GetVersion");
    printf("version %s\n", version());

    Callbacks callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = NULL;
    fmi2FMUstate state = NULL;
    char *bytes = NULL;
    size_t n_bytes = 0;
    char line[1 << 16];
    while (fgets(line, sizeof line, stdin)) {
        line[strcspn(line, "\r\n")] = 0;
        char command[64] = "";
        int used = 0;
        if (sscanf(line, "%63s %n", command, &used) < 1) continue;
        char *rest = line + used;
        fmi2Status s = fmi2OK;
        if (!strcmp(command, "instantiate")) {
            c = instantiate(rest, 1, argv[3], argv[2], &callbacks, 0, 1);
            printf("instantiate %s\n", c ? "ok" : "null");
            fflush(stdout);
            continue;
        } else if (!strcmp(command, "setup")) s = setup(c, 0, 0.0, atof(rest), 0, 0.0);
        else if (!strcmp(command, "enter")) s = enter(c);
        else if (!strcmp(command, "exit")) s = exit_init(c);
        else if (!strcmp(command, "terminate")) s = terminate(c);
        else if (!strcmp(command, "reset")) s = reset(c);
        else if (!strcmp(command, "free") || !strcmp(command, "free_again")) free_instance(c);
        else if (!strcmp(command, "setr") || !strcmp(command, "seti") || !strcmp(command, "setb")) {
            fmi2ValueReference vr = (fmi2ValueReference)strtoul(rest, &rest, 10);
            double x = strtod(rest, NULL);
            int n = (int)x;
            s = command[3] == 'r' ? set_real(c, &vr, 1, &x) : command[3] == 'i' ? set_int(c, &vr, 1, &n)
                                                                                : set_bool(c, &vr, 1, &n);
        } else if (!strcmp(command, "sets")) {
            fmi2ValueReference vr = (fmi2ValueReference)strtoul(rest, &rest, 10);
            const char *text = rest + (*rest == ' ');
            s = set_str(c, &vr, 1, &text);
        } else if (!strncmp(command, "get", 3) && strlen(command) == 4) {
            fmi2ValueReference vrs[256];
            size_t n = 0;
            char *p = rest;
            while (n < 256) {
                char *end;
                unsigned long vr = strtoul(p, &end, 10);
                if (end == p) break;
                vrs[n++] = (fmi2ValueReference)vr;
                p = end;
            }
            printf("%s", command);
            if (command[3] == 'r') {
                double v[256];
                s = get_real(c, vrs, n, v);
                for (size_t i = 0; s <= fmi2Warning && i < n; i++) printf(" %.17g", v[i]);
            } else if (command[3] == 's') {
                const char *v[256];
                s = get_str(c, vrs, n, v);
                for (size_t i = 0; s <= fmi2Warning && i < n; i++) printf(" [%s]", v[i]);
            } else {
                int v[256];
                s = command[3] == 'i' ? get_int(c, vrs, n, v) : get_bool(c, vrs, n, v);
                for (size_t i = 0; s <= fmi2Warning && i < n; i++) printf(" %d", v[i]);
            }
            printf(" | status %d\n", (int)s);
            fflush(stdout);
            continue;
        } else if (!strcmp(command, "dostep")) {
            double t = strtod(rest, &rest), h = strtod(rest, NULL);
            s = do_step(c, t, h, 1);
        } else if (!strcmp(command, "run")) {
            int steps = (int)strtol(rest, &rest, 10);
            double h = strtod(rest, &rest);
            int nin = (int)strtol(rest, &rest, 10);
            fmi2ValueReference in[64], out[256];
            for (int i = 0; i < nin; i++) in[i] = (fmi2ValueReference)strtoul(rest, &rest, 10);
            int nout = (int)strtol(rest, &rest, 10);
            for (int i = 0; i < nout; i++) out[i] = (fmi2ValueReference)strtoul(rest, &rest, 10);
            double x[64], y[256], t = 0.0;
            for (int k = 0; k < steps && s <= fmi2Warning; k++) {
                if (!fgets(line, sizeof line, stdin)) break;
                char *p = line;
                for (int i = 0; i < nin; i++) x[i] = strtod(p, &p);
                s = set_real(c, in, (size_t)nin, x);
                if (s <= fmi2Warning) s = do_step(c, t, h, 1);
                if (s <= fmi2Warning) s = get_real(c, out, (size_t)nout, y);
                printf("y");
                for (int i = 0; i < nout; i++) printf(" %.17g", y[i]);
                printf("\n");
                t = (k + 1) * h;
            }
        } else if (!strcmp(command, "savestate")) s = get_state(c, &state);
        else if (!strcmp(command, "restorestate")) s = set_state(c, state);
        else if (!strcmp(command, "freestate")) s = free_state(c, &state);
        else if (!strcmp(command, "serialize")) {
            s = state_size(c, state, &n_bytes);
            if (s <= fmi2Warning) {
                free(bytes);
                bytes = malloc(n_bytes);
                s = serialize(c, state, bytes, n_bytes);
            }
        } else if (!strcmp(command, "deserialize")) {
            fmi2FMUstate fresh = NULL;
            s = deserialize(c, bytes, n_bytes, &fresh);
            if (s <= fmi2Warning) s = set_state(c, fresh);
            if (fresh) free_state(c, &fresh);
        } else if (!strcmp(command, "corrupt")) {
            if (bytes && n_bytes > 200) bytes[n_bytes - 7] ^= 0x5a;
        } else if (!strcmp(command, "null_vr_get")) {
            double v[2];
            s = get_real(c, NULL, 2, v);
        } else if (!strcmp(command, "null_value_set")) {
            fmi2ValueReference vr = 0;
            s = set_real(c, &vr, 1, NULL);
        } else if (!strcmp(command, "garbage_component")) {
            double v = 1.0;
            fmi2ValueReference vr = 0;
            s = set_real((fmi2Component)(void *)&v, &vr, 1, &v);
        } else if (!strcmp(command, "garbage_state")) {
            double junk[8] = {0};
            s = set_state(c, (fmi2FMUstate)junk);
        } else if (!strcmp(command, "huge_nvr")) {
            fmi2ValueReference vr = 0;
            double v = 0;
            s = get_real(c, &vr, (size_t)-1, &v);
        } else if (!strcmp(command, "second") && argc == 7) {
            void *lib2 = dlopen(argv[4], RTLD_NOW | RTLD_LOCAL);
            if (!lib2) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 3; }
            void *first = lib;
            lib = lib2;
            fmi2Component (*instantiate2)(const char *, int, const char *, const char *, const Callbacks *, int, int) =
                sym("fmi2Instantiate");
            fmi2Status (*setup2)(fmi2Component, int, double, double, int, double) = sym("fmi2SetupExperiment");
            fmi2Status (*enter2)(fmi2Component) = sym("fmi2EnterInitializationMode");
            fmi2Status (*exit2)(fmi2Component) = sym("fmi2ExitInitializationMode");
            fmi2Status (*step2)(fmi2Component, double, double, int) = sym("fmi2DoStep");
            fmi2Status (*terminate2)(fmi2Component) = sym("fmi2Terminate");
            void (*free2)(fmi2Component) = sym("fmi2FreeInstance");
            lib = first;
            fmi2Component c2 = instantiate2("second", 1, argv[6], argv[5], &callbacks, 0, 1);
            s = c2 ? fmi2OK : fmi2Error;
            if (s == fmi2OK) s = setup2(c2, 0, 0.0, 0.0, 0, 0.0);
            if (s == fmi2OK) s = enter2(c2);
            if (s == fmi2OK) s = exit2(c2);
            for (int k = 0; k < 200 && s == fmi2OK; k++) s = step2(c2, k * 0.005, 0.005, 1);
            if (s == fmi2OK) s = terminate2(c2);
            if (c2) free2(c2);
        } else if (!strcmp(command, "unsupported")) {
            s = directional(c, NULL, 0, NULL, 0, NULL, NULL);
        } else {
            fprintf(stderr, "unknown command %s\n", command);
            return 2;
        }
        printf("%s %d\n", command, (int)s);
        fflush(stdout);
    }
    free(bytes);
    printf("done\n");
    return 0;
}
