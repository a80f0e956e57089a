#include "notify.hpp"
