// proto <-> plain struct (config_internal.h). The structs in common/config.h list their fields
// once, in Serialize; the two archives here walk that list and find each field in the proto
// by name, so a field is read, written, compared and printed without being named again.
// Agreement of the two schemas is checked as they are used: a struct field with no proto
// field of that name and type, or a proto field no struct lists, is a programmer error that
// aborts at the first config read or written (every test that loads a config catches it).

#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>

#include <cstdint>
#include <string>
#include <type_traits>
#include <vector>

#include "common/check.h"
#include "common/proto/config.pb.h"
#include "common/proto/config_internal.h"

namespace tdm::common::config_internal {
namespace {

namespace pb = ::google::protobuf;

// Enumerators carry the proto's numbers, so values convert by number. These tie each name to
// its number at compile time.
static_assert(static_cast<int>(Activation::kRelu) == proto::NetworkConfig::RELU);
static_assert(static_cast<int>(Activation::kSoftplus) == proto::NetworkConfig::SOFTPLUS);
static_assert(static_cast<int>(Algorithm::kTdm) == proto::ExperimentConfig::TDM);
static_assert(static_cast<int>(Algorithm::kDdpg) == proto::ExperimentConfig::DDPG);
static_assert(static_cast<int>(Algorithm::kDdpgSparse) == proto::ExperimentConfig::DDPG_SPARSE);
static_assert(static_cast<int>(Algorithm::kHer) == proto::ExperimentConfig::HER);
static_assert(static_cast<int>(Algorithm::kModelBased) == proto::ExperimentConfig::MODEL_BASED);
static_assert(static_cast<int>(CriticStructure::kVectorized) == proto::ExperimentConfig::VECTORIZED);
static_assert(static_cast<int>(CriticStructure::kScalar) == proto::ExperimentConfig::SCALAR);
static_assert(static_cast<int>(CriticStructure::kNorm) == proto::ExperimentConfig::NORM);
static_assert(static_cast<int>(GoalStrategy::kFuture) == proto::RelabelConfig::FUTURE);
static_assert(static_cast<int>(GoalStrategy::kBuffer) == proto::RelabelConfig::BUFFER);
static_assert(static_cast<int>(GoalStrategy::kRollout) == proto::RelabelConfig::ROLLOUT);
static_assert(static_cast<int>(GoalStrategy::kStored) == proto::RelabelConfig::STORED);
static_assert(static_cast<int>(CriticLoss::kHuber) == proto::OptimConfig::HUBER);
static_assert(static_cast<int>(CriticLoss::kMse) == proto::OptimConfig::MSE);
static_assert(static_cast<int>(TargetUpdate::kPolyak) == proto::OptimConfig::POLYAK);
static_assert(static_cast<int>(TargetUpdate::kHard) == proto::OptimConfig::HARD);
static_assert(static_cast<int>(PlanMode::kDirect) == proto::DIRECT);
static_assert(static_cast<int>(PlanMode::kGoalSampling) == proto::GOAL_SAMPLING);
static_assert(static_cast<int>(PlanMode::kMultiStep) == proto::MULTI_STEP);
static_assert(static_cast<int>(PlanMode::kModelBased) == proto::MODEL_BASED);
static_assert(static_cast<int>(PlanMode::kPusherStages) == proto::PUSHER_STAGES);
static_assert(static_cast<int>(PlannerPrecision::kFp32) == proto::PlannerConfig::FP32);
static_assert(static_cast<int>(PlannerPrecision::kBf16) == proto::PlannerConfig::BF16);
static_assert(static_cast<int>(ExpiryAction::kHold) == proto::RobotConfig::HOLD);
static_assert(static_cast<int>(ExpiryAction::kZeroTorque) == proto::RobotConfig::ZERO_TORQUE);

template <typename T>
struct IsList : std::false_type {};
template <typename T>
struct IsList<std::vector<T>> : std::true_type {};

template <typename T>
constexpr bool kIsStruct = std::is_class_v<T> && !std::is_same_v<T, std::string> && !IsList<T>::value;

// The proto type a struct field of type T must have.
template <typename T>
constexpr pb::FieldDescriptor::CppType CppTypeFor() {
  using C = pb::FieldDescriptor;
  if constexpr (std::is_same_v<T, bool>)
    return C::CPPTYPE_BOOL;
  else if constexpr (std::is_enum_v<T>)
    return C::CPPTYPE_ENUM;
  else if constexpr (std::is_same_v<T, int32_t>)
    return C::CPPTYPE_INT32;
  else if constexpr (std::is_same_v<T, int64_t>)
    return C::CPPTYPE_INT64;
  else if constexpr (std::is_same_v<T, uint64_t>)
    return C::CPPTYPE_UINT64;
  else if constexpr (std::is_same_v<T, double>)
    return C::CPPTYPE_DOUBLE;
  else if constexpr (std::is_same_v<T, std::string>)
    return C::CPPTYPE_STRING;
  else if constexpr (kIsStruct<T>)
    return C::CPPTYPE_MESSAGE;
  else
    static_assert(sizeof(T) == 0, "a config field type the archives do not handle");
}

template <typename T>
struct ElementOf {
  using type = T;
};
template <typename T>
struct ElementOf<std::vector<T>> {
  using type = T;
};

template <typename T>
void CheckShape(const pb::FieldDescriptor* field) {
  using Element = typename ElementOf<T>::type;
  TDM_CHECK(field->is_repeated() == IsList<T>::value && field->cpp_type() == CppTypeFor<Element>(),
            "common/config.h's '{}' does not match config.proto's {} ({}{})", field->name(), field->full_name(),
            field->is_repeated() ? "repeated " : "", field->cpp_type_name());
}

// The proto field a struct member of type T names; a missing or mismatched one aborts.
template <typename T>
const pb::FieldDescriptor* FieldFor(const pb::Descriptor* descriptor, const char* name) {
  const pb::FieldDescriptor* field = descriptor->FindFieldByName(name);
  TDM_CHECK(field != nullptr, "common/config.h lists '{}', which {} (config.proto) does not have", name,
            descriptor->full_name());
  CheckShape<T>(field);
  return field;
}

template <typename T>
T GetOne(const pb::Message& m, const pb::FieldDescriptor* f, int index) {
  const pb::Reflection* r = m.GetReflection();
  const bool list = index >= 0;
  if constexpr (std::is_same_v<T, bool>)
    return list ? r->GetRepeatedBool(m, f, index) : r->GetBool(m, f);
  else if constexpr (std::is_enum_v<T>) {
    return static_cast<T>(list ? r->GetRepeatedEnumValue(m, f, index) : r->GetEnumValue(m, f));
  } else if constexpr (std::is_same_v<T, int32_t>)
    return list ? r->GetRepeatedInt32(m, f, index) : r->GetInt32(m, f);
  else if constexpr (std::is_same_v<T, int64_t>)
    return list ? r->GetRepeatedInt64(m, f, index) : r->GetInt64(m, f);
  else if constexpr (std::is_same_v<T, uint64_t>) {
    return list ? r->GetRepeatedUInt64(m, f, index) : r->GetUInt64(m, f);
  } else if constexpr (std::is_same_v<T, double>) {
    return list ? r->GetRepeatedDouble(m, f, index) : r->GetDouble(m, f);
  } else {
    static_assert(std::is_same_v<T, std::string>);
    return list ? r->GetRepeatedString(m, f, index) : r->GetString(m, f);
  }
}

// Sets (or, for a list, adds) one value.
template <typename T>
void PutOne(const T& value, const pb::FieldDescriptor* f, pb::Message* m) {
  const pb::Reflection* r = m->GetReflection();
  const bool list = f->is_repeated();
  if constexpr (std::is_same_v<T, bool>)
    list ? r->AddBool(m, f, value) : r->SetBool(m, f, value);
  else if constexpr (std::is_enum_v<T>) {
    // a number that is no enumerator would vanish into the unknown fields: that is a cast-in
    // value, a programmer error
    const pb::EnumValueDescriptor* e = f->enum_type()->FindValueByNumber(static_cast<int>(value));
    TDM_CHECK(e != nullptr, "config field {} holds {}, which is not a {} value ({})", f->full_name(),
              static_cast<int>(value), f->enum_type()->name(), EnumNames(f->enum_type()));
    list ? r->AddEnum(m, f, e) : r->SetEnum(m, f, e);
  } else if constexpr (std::is_same_v<T, int32_t>)
    list ? r->AddInt32(m, f, value) : r->SetInt32(m, f, value);
  else if constexpr (std::is_same_v<T, int64_t>)
    list ? r->AddInt64(m, f, value) : r->SetInt64(m, f, value);
  else if constexpr (std::is_same_v<T, uint64_t>)
    list ? r->AddUInt64(m, f, value) : r->SetUInt64(m, f, value);
  else if constexpr (std::is_same_v<T, double>)
    list ? r->AddDouble(m, f, value) : r->SetDouble(m, f, value);
  else {
    static_assert(std::is_same_v<T, std::string>);
    list ? r->AddString(m, f, value) : r->SetString(m, f, value);
  }
}

// Reads the fields the proto has onto a struct that starts at its defaults.
class ProtoReader {
 public:
  ProtoReader(const pb::Message& message, std::string path, const PresentSet& present)
      : message_(message), path_(std::move(path)), present_(present) {}

  template <typename T>
  void Visit(const char* name, T* value) {
    const pb::FieldDescriptor* field = FieldFor<T>(message_.GetDescriptor(), name);
    const pb::Reflection* r = message_.GetReflection();
    const std::string path = JoinPath(path_, name);
    if constexpr (IsList<T>::value) {
      if (present_.count(path) == 0) return;  // not written: the default list stays
      value->clear();
      for (int i = 0; i < r->FieldSize(message_, field); ++i) {
        value->push_back(GetOne<typename T::value_type>(message_, field, i));
      }
    } else if constexpr (kIsStruct<T>) {
      ProtoReader nested(r->GetMessage(message_, field), path, present_);
      value->Serialize(&nested);
    } else {
      if (r->HasField(message_, field)) *value = GetOne<T>(message_, field, -1);
    }
  }

 private:
  const pb::Message& message_;
  std::string path_;
  const PresentSet& present_;
};

// Writes every field, then checks that none of the proto's was left out.
class ProtoWriter {
 public:
  explicit ProtoWriter(pb::Message* message) : message_(message) {}

  template <typename T>
  void Visit(const char* name, T* value) {
    const pb::FieldDescriptor* field = FieldFor<T>(message_->GetDescriptor(), name);
    const pb::Reflection* r = message_->GetReflection();
    if constexpr (IsList<T>::value) {
      r->ClearField(message_, field);
      for (const auto& item : *value) PutOne(item, field, message_);
    } else if constexpr (kIsStruct<T>) {
      ProtoWriter nested(r->MutableMessage(message_, field));
      value->Serialize(&nested);
      nested.CheckComplete();
    } else {
      PutOne(*value, field, message_);
    }
  }

  void CheckComplete() const {
    const pb::Descriptor* d = message_->GetDescriptor();
    for (int i = 0; i < d->field_count(); ++i) {
      const pb::FieldDescriptor* field = d->field(i);
      TDM_CHECK(field->is_repeated() || message_->GetReflection()->HasField(*message_, field),
                "config.proto's {} is listed in no Serialize of common/config.h", field->full_name());
    }
  }

 private:
  pb::Message* message_;
};

}  // namespace

ExperimentConfig FromProto(const proto::ExperimentConfig& message, const PresentSet& present_repeated) {
  ExperimentConfig config;
  ProtoReader reader(message, "", present_repeated);
  config.Serialize(&reader);
  return config;
}

proto::ExperimentConfig ToProto(const ExperimentConfig& config) {
  proto::ExperimentConfig message;
  ProtoWriter writer(&message);
  // Serialize only reads through the pointers the writer is given
  const_cast<ExperimentConfig&>(config).Serialize(&writer);
  writer.CheckComplete();
  return message;
}

}  // namespace tdm::common::config_internal
