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
 *   runi N H NIN VR... NINT VR... NOUT VR...   likewise with NINT Integer inputs after the Reals
 *   savestate | restorestate | serialize | deserialize       FMU state (one slot, one byte buffer)
 *   null_vr_get | null_value_set | garbage_component | garbage_state | huge_nvr   hostile calls
 *   unsupported                                              directional derivative etc.
 *   second         with BINARY2 URI2 GUID2 as extra arguments: a second FMU's library in the same
 *                  process — instantiate, initialise, 200 steps of 5 ms, terminate, free
 *
 * Every function pointer has the FMI 2.0.1 standard's type (fmi2FunctionTypes.h, compiled with
 * -I fmu_src/), so a call that drifts from the standard's signature does not compile.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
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
    fmi2InstantiateTYPE *instantiate = sym("fmi2Instantiate");
    fmi2FreeInstanceTYPE *free_instance = sym("fmi2FreeInstance");
    fmi2SetupExperimentTYPE *setup = sym("fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter = sym("fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exit_init = sym("fmi2ExitInitializationMode");
    fmi2TerminateTYPE *terminate = sym("fmi2Terminate");
    fmi2ResetTYPE *reset = sym("fmi2Reset");
    fmi2SetRealTYPE *set_real = sym("fmi2SetReal");
    fmi2GetRealTYPE *get_real = sym("fmi2GetReal");
    fmi2SetIntegerTYPE *set_int = sym("fmi2SetInteger");
    fmi2GetIntegerTYPE *get_int = sym("fmi2GetInteger");
    fmi2SetBooleanTYPE *set_bool = sym("fmi2SetBoolean");
    fmi2GetBooleanTYPE *get_bool = sym("fmi2GetBoolean");
    fmi2SetStringTYPE *set_str = sym("fmi2SetString");
    fmi2GetStringTYPE *get_str = sym("fmi2GetString");
    fmi2DoStepTYPE *do_step = sym("fmi2DoStep");
    fmi2GetFMUstateTYPE *get_state = sym("fmi2GetFMUstate");
    fmi2SetFMUstateTYPE *set_state = sym("fmi2SetFMUstate");
    fmi2FreeFMUstateTYPE *free_state = sym("fmi2FreeFMUstate");
    fmi2SerializedFMUstateSizeTYPE *state_size = sym("fmi2SerializedFMUstateSize");
    fmi2SerializeFMUstateTYPE *serialize = sym("fmi2SerializeFMUstate");
    fmi2DeSerializeFMUstateTYPE *deserialize = sym("fmi2DeSerializeFMUstate");
    fmi2GetDirectionalDerivativeTYPE *directional = sym("fmi2GetDirectionalDerivative");
    fmi2GetVersionTYPE *version = sym("fmi2GetVersion");
    printf("version %s\n", version());

    const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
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
        } else if (!strcmp(command, "run") || !strcmp(command, "runi")) {
            /* runi: after the Real inputs, NINT Integer inputs (a GNSS solution counter, say) */
            int steps = (int)strtol(rest, &rest, 10);
            double h = strtod(rest, &rest);
            int nin = (int)strtol(rest, &rest, 10);
            fmi2ValueReference in[64], in_int[16], out[256];
            for (int i = 0; i < nin; i++) in[i] = (fmi2ValueReference)strtoul(rest, &rest, 10);
            int nint = command[3] == 'i' ? (int)strtol(rest, &rest, 10) : 0;
            for (int i = 0; i < nint; i++) in_int[i] = (fmi2ValueReference)strtoul(rest, &rest, 10);
            int nout = (int)strtol(rest, &rest, 10);
            for (int i = 0; i < nout; i++) out[i] = (fmi2ValueReference)strtoul(rest, &rest, 10);
            double x[64], y[256], t = 0.0;
            fmi2Integer xi[16];
            for (int k = 0; k < steps && s <= fmi2Warning; k++) {
                if (!fgets(line, sizeof line, stdin)) break;
                char *p = line;
                for (int i = 0; i < nin; i++) x[i] = strtod(p, &p);
                for (int i = 0; i < nint; i++) xi[i] = (fmi2Integer)strtol(p, &p, 10);
                s = set_real(c, in, (size_t)nin, x);
                if (s <= fmi2Warning && nint > 0) s = set_int(c, in_int, (size_t)nint, xi);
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
            fmi2InstantiateTYPE *instantiate2 = sym("fmi2Instantiate");
            fmi2SetupExperimentTYPE *setup2 = sym("fmi2SetupExperiment");
            fmi2EnterInitializationModeTYPE *enter2 = sym("fmi2EnterInitializationMode");
            fmi2ExitInitializationModeTYPE *exit2 = sym("fmi2ExitInitializationMode");
            fmi2DoStepTYPE *step2 = sym("fmi2DoStep");
            fmi2TerminateTYPE *terminate2 = sym("fmi2Terminate");
            fmi2FreeInstanceTYPE *free2 = sym("fmi2FreeInstance");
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
