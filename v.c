#include "test_vectors.h"
