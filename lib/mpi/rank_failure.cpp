#include "lib/mpi/rank_failure.h"

#include <atomic>
#include <new>
#include <string>
#include <vector>

#include "format/error.h"

namespace octvol::mpi {

namespace {

std::atomic<bool> gAgreed{false};

// The kinds an error travels as between ranks.
enum Kind : int { kUsage = 1, kInput, kFormat, kIo, kMemory, kOther };

std::pair<int, std::string> describe(const std::exception_ptr& failure) {
  try {
    std::rethrow_exception(failure);
  } catch (const UsageError& e) {
    return {kUsage, e.what()};
  } catch (const InputError& e) {
    return {kInput, e.what()};
  } catch (const FormatError& e) {
    return {kFormat, e.what()};
  } catch (const IoError& e) {
    return {kIo, e.what()};
  } catch (const std::bad_alloc&) {
    return {kMemory, "out of memory: the system refused an allocation"};
  } catch (const std::exception& e) {
    return {kOther, e.what()};
  } catch (...) {
    return {kOther, "an unknown exception"};
  }
}

[[noreturn]] void throwAs(int kind, const std::string& message) {
  switch (kind) {
    case kUsage:
      throw UsageError(message);
    case kInput:
      throw InputError(message);
    case kFormat:
      throw FormatError(message);
    case kIo:
    case kMemory:
      throw IoError(message);
    default:
      throw Error(message);
  }
}

}  // namespace

bool failureAgreed() { return gAgreed; }

void agreeOnFailure(MPI_Comm comm, const std::exception_ptr& failure) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  int first = failure ? rank : size;
  MPI_Allreduce(MPI_IN_PLACE, &first, 1, MPI_INT, MPI_MIN, comm);
  if (first == size) return;
  // The lowest failing rank tells the others what happened.
  int head[2] = {0, 0};  // kind, message length
  std::string message;
  if (rank == first) {
    auto [kind, text] = describe(failure);
    message = std::move(text);
    head[0] = kind;
    head[1] = int(std::min<size_t>(message.size(), 1 << 20));
  }
  MPI_Bcast(head, 2, MPI_INT, first, comm);
  message.resize(size_t(head[1]));
  MPI_Bcast(message.data(), head[1], MPI_CHAR, first, comm);
  gAgreed = true;
  if (failure) std::rethrow_exception(failure);
  throwAs(head[0],
          "rank " + std::to_string(first) + " of " + std::to_string(size) + ": " + message);
}

}  // namespace octvol::mpi
