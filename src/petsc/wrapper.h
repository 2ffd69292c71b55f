#include <petscksp.h>
#include <petscmat.h>
#include <petscvec.h>
#include <petscis.h>
